/*
 * port/common/run_host.c - the host (gcc, x86-64) build of the fixed input sequence.
 *
 *   walknet-runner            print the sequence's lines on stdout (the reference
 *                             text that the QEMU images must reproduce exactly)
 *   walknet-runner --bench N  run the sequence N times without output and print
 *                             host_ns_per_tick: the mean wall time of one
 *                             wn_agent_step(), measured between the runner's markers
 *                             with CLOCK_MONOTONIC, minus the cost of an empty bracket.
 * Host code: it may use stdio and the clock; the core it links stays integer-only.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "runner.h"

typedef struct {
    struct timespec t0;
    int64_t total_ns;
    int64_t brackets;
} host_timer_t;

static int64_t ns_of(const struct timespec *t)
{
    return (int64_t)t->tv_sec * 1000000000 + t->tv_nsec;
}

static void timer_begin(void *ctx)
{
    host_timer_t *t = ctx;
    clock_gettime(CLOCK_MONOTONIC, &t->t0);
}

static void timer_end(void *ctx)
{
    host_timer_t *t = ctx;
    struct timespec t1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    t->total_ns += ns_of(&t1) - ns_of(&t->t0);
    t->brackets++;
}

static void write_stdout(void *ctx, const char *line)
{
    (void)ctx;
    fputs(line, stdout);
}

int main(int argc, char **argv)
{
    static wn_runner_t run;
    if (argc == 3 && strcmp(argv[1], "--bench") == 0) {
        const long reps = strtol(argv[2], NULL, 10);
        host_timer_t empty = {{0, 0}, 0, 0}, full = {{0, 0}, 0, 0};
        const wn_runner_hooks_t hooks = {NULL, timer_begin, timer_end, &full};
        const int64_t calib_n = 1000000;
        uint32_t hash0 = 0u;
        int64_t i;
        long r;
        for (i = 0; i < calib_n; ++i) {
            timer_begin(&empty);
            timer_end(&empty);
        }
        for (r = 0; r < reps; ++r) {
            const uint32_t h = wn_runner_run(&run, WN_RUNNER_TICKS, &hooks);
            if (r == 0) {
                hash0 = h;
            } else if (h != hash0) {
                fprintf(stderr, "run %ld gave hash %08x, run 0 gave %08x\n", r, h, hash0);
                return 1;
            }
        }
        {
            /* Every bracket, the calibration ones included, costs bracket_ns. */
            const double bracket_ns = (double)empty.total_ns / (double)empty.brackets;
            const int64_t steps = full.brackets - (int64_t)reps * WN_RUNNER_CALIBRATION_BRACKETS;
            const double step_ns =
                ((double)full.total_ns - (double)full.brackets * bracket_ns) / (double)steps;
            printf("host_ns_per_tick %.1f\nhost_marker_overhead_ns %.1f\nhost_steps %lld\nhash %08x\n",
                   step_ns, bracket_ns, (long long)steps, hash0);
        }
        return 0;
    }
    (void)wn_runner_run(&run, WN_RUNNER_TICKS, &(wn_runner_hooks_t){write_stdout, NULL, NULL, NULL});
    return 0;
}
