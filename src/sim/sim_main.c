/* sim_main.c: the program dbw-sim (see src/sim/dbw_sim_cli.c and README "dbw-sim"). */
#include <stdio.h>

#include "common/dbw_version.h"
#include "sim/dbw_sim.h"

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-sim"))
        return 0;
    return dbw_sim_cli(argc, argv, stdout, stderr);
}
