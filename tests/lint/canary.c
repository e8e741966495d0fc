/*
 * canary.c - not firmware: the check of the checkers (make lint-canary, mk/lint.mk). Each
 * function holds a defect that the firmware's lint configuration must report, so that a
 * configuration that silently checks nothing (a typo in Checks, a file not found) fails.
 */
#include <stdint.h>

int32_t wn_lint_canary_bounds(void);
int32_t wn_lint_canary_dead_store(int32_t a);

/* cppcheck: arrayIndexOutOfBounds. */
int32_t wn_lint_canary_bounds(void)
{
    int32_t buf[4] = {0, 1, 2, 3};
    return buf[4];
}

/* clang-tidy: clang-analyzer-deadcode.DeadStores (the first value is never read). */
int32_t wn_lint_canary_dead_store(int32_t a)
{
    int32_t x = a * 2;
    x = a + 1;
    return x;
}
