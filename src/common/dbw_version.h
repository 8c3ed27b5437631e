/* dbw_version.h: the one version string every dbw program prints for --version. */
#ifndef DBW_VERSION_H
#define DBW_VERSION_H

#include <stdbool.h>

/* The build's version: `git describe --tags --always --dirty` of the tree at
 * build time, or "unknown" when it was not built from a git checkout
 * (Makefile, DBW_VERSION). Never NULL. */
const char *dbw_version(void);

/* When argv[1] is "--version": prints "PROG VERSION\n" on stdout and returns
 * true (the caller exits 0); otherwise prints nothing and returns false. */
bool dbw_version_arg(int argc, char **argv, const char *prog);

#endif
