/*
 * tests/qemu/float_canary.c - a negative control: an image that DOES use soft float
 * and the heap, which tools/check_nofloat.sh must reject (mk/arm.mk checks that it
 * does, so a broken checker cannot pass silently). volatile keeps the work at run time.
 */
#include <stdlib.h>

int main(void)
{
    volatile float f = 1.5f;
    volatile double d = 2.25;
    char *volatile p = malloc(16);
    f = f * 3.0f;
    d = d / (double)f;
    free(p);
    return (int)d;
}
