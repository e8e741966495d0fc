/*
 * port/common/runner.h - the fixed input sequence that every build of the agent runs.
 *
 * Six leg agents (L1..R3) walk on ideal kinematic plants: each leg's joint angles
 * are the joint targets it commanded in the previous tick, its ground contact comes
 * from the foot height (direct kinematics, Fig 4b) against a stepped terrain, and
 * its neighbour table is filled with the other legs' broadcasts of the previous
 * tick (one tick of bus latency, as on CAN). The body command (stand, several
 * speeds, stand again) and one period of lost broadcasts (a neighbour that goes
 * stale) are functions of the tick number alone. Everything is integer arithmetic,
 * so the host build (gcc, x86-64) and the Cortex-M0/M3 builds under QEMU must print
 * the same text, byte for byte (tests/qemu/compare_runs.py checks that).
 *
 * The port supplies the hooks: where a line of text goes, and two marker calls
 * around every wn_agent_step() that QEMU's instruction trace and the host timer
 * use to measure exactly one agent step (tools/bench_firmware.py).
 */
#ifndef WALKNET_PORT_RUNNER_H
#define WALKNET_PORT_RUNNER_H

#include <stdint.h>
#include "walknet/agent.h"

/* Default length of the sequence, in control ticks (overridable at build time). */
#ifndef WN_RUNNER_TICKS
#define WN_RUNNER_TICKS 400
#endif

/* Empty marker brackets issued before the first tick, to calibrate marker overhead. */
#define WN_RUNNER_CALIBRATION_BRACKETS 4

typedef struct {
    void (*write)(void *ctx, const char *line); /* one NUL-terminated line; NULL = discard */
    void (*step_begin)(void *ctx);              /* just before each wn_agent_step() */
    void (*step_end)(void *ctx);                /* just after it */
    void *ctx;
} wn_runner_hooks_t;

/* All the state of one run: the six agents and their plants (no globals). */
typedef struct {
    wn_agent_t agent[WN_LEG_COUNT];
    wn_q16_t q[WN_LEG_COUNT][WN_JOINTS];  /* plant joint angles, rad */
    wn_leg_state_t heard[WN_LEG_COUNT];   /* last broadcast delivered from each leg */
    uint16_t age_ms[WN_LEG_COUNT];        /* since that broadcast, saturating */
    uint8_t ever_heard[WN_LEG_COUNT];
    int64_t body_x;                       /* distance walked, Q16 m */
    uint32_t hash;                        /* FNV-1a of every line written */
} wn_runner_t;

/*
 * Run the sequence for `ticks` control ticks. Lines: one header, one line per leg
 * per tick, one closing line with the FNV-1a hash of all lines before it.
 * Returns that hash.
 */
uint32_t wn_runner_run(wn_runner_t *r, uint32_t ticks, const wn_runner_hooks_t *hooks);

#endif
