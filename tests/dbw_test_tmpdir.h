/* dbw_test_tmpdir.h: a test binary's scratch folder under /tmp, made by its
 * cmocka setup and removed, with everything in it, by its teardown:
 *
 *   static char dir[64];
 *   static int setup(void **state) { (void)state; return dbw_test_tmpdir_make(dir, sizeof dir,
 * "test_x"); } static int teardown(void **state) { (void)state; return dbw_test_tmpdir_remove(dir);
 * }
 *
 * Both return 0 on success, -1 otherwise (cmocka's fixture convention). */
#ifndef DBW_TEST_TMPDIR_H
#define DBW_TEST_TMPDIR_H

#include <stdio.h>
#include <stdlib.h>

/* dir (cap bytes) = a new folder /tmp/NAME.XXXXXX (mkdtemp) */
static inline int dbw_test_tmpdir_make(char *dir, size_t cap, const char *name)
{
    snprintf(dir, cap, "/tmp/%s.XXXXXX", name);
    return mkdtemp(dir) ? 0 : -1;
}

/* rm -rf dir */
static inline int dbw_test_tmpdir_remove(const char *dir)
{
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

#endif
