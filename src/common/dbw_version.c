/* dbw_version.c: the build's version string (generated dbw_version_gen.h). */
#include "common/dbw_version.h"

#include <stdio.h>
#include <string.h>

#include "dbw_version_gen.h" /* $(GEN): #define DBW_VERSION "..." */

const char *dbw_version(void)
{
    return DBW_VERSION;
}

bool dbw_version_arg(int argc, char **argv, const char *prog)
{
    if (argc < 2 || strcmp(argv[1], "--version") != 0)
        return false;
    printf("%s %s\n", prog, DBW_VERSION);
    return true;
}
