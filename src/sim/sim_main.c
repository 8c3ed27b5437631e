/* sim_main.c: the program dbw-sim (see src/sim/dbw_sim_cli.c and README "dbw-sim"). */
#include <stdio.h>

#include "sim/dbw_sim.h"

int main(int argc, char **argv) { return dbw_sim_cli(argc, argv, stdout, stderr); }
