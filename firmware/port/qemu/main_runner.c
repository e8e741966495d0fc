/*
 * port/qemu/main_runner.c - the QEMU image that runs the fixed input sequence
 * (port/common/runner.c) and prints its lines through semihosting.
 *
 * The two marker functions bracket every wn_agent_step(); tools/bench_firmware.py
 * finds their addresses in the ELF and counts the instructions that QEMU's
 * `-singlestep -d exec,nochain` trace shows between them. They are noinline and
 * their bodies differ (distinct asm comments), so -Os never inlines or merges them.
 */
#include "runner.h"
#include "semihost.h"

void wn_mark_step_begin(void *ctx) __attribute__((noinline));
void wn_mark_step_end(void *ctx) __attribute__((noinline));

void wn_mark_step_begin(void *ctx)
{
    (void)ctx;
    __asm__ volatile("@ wn_mark_step_begin" ::: "memory");
}

void wn_mark_step_end(void *ctx)
{
    (void)ctx;
    __asm__ volatile("@ wn_mark_step_end" ::: "memory");
}

static void write_line(void *ctx, const char *line)
{
    (void)ctx;
    wn_semihost_write0(line);
}

int main(void)
{
    wn_runner_t run;
    const wn_runner_hooks_t hooks = {write_line, wn_mark_step_begin, wn_mark_step_end, 0};
    (void)wn_runner_run(&run, WN_RUNNER_TICKS, &hooks);
    return 0;
}
