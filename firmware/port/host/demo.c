/*
 * demo.c - six leg agents on an ideal kinematic plant, printed (host only).
 *
 * The plant: joint angles = last joint targets, ground contact at or below
 * -stance_height + 0.5 mm; every agent sees the others' states of the previous tick.
 * The built-in sequence: 10 s at 0.05 m/s, 10 s at 0.25 m/s, then walk = 0 (every leg
 * finishes its swing and stands). Printed: every state change (lift-off / touchdown
 * with foot x, PEP and AEP) during the first 3 s of each phase, and a gait line per
 * second (share of ticks per footfall class, legs on the ground). usage: demo [-q]
 */
#include <stdio.h>
#include <string.h>

#include "walknet/agent.h"

static int classify(const int sw[WN_LEG_COUNT], int *n_out)
{
    int n = 0, i, a = -1, b = -1;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        if (sw[i]) {
            b = a < 0 ? b : (b < 0 ? i : b);
            a = a < 0 ? i : a;
            n++;
        }
    }
    *n_out = n;
    if (n == 0) {
        return 3;
    }
    if (n == 1) {
        return 2;
    }
    if (n == 2) {
        return ((a < 3) != (b < 3) && a % 3 != b % 3) ? 1 : 4;
    }
    if (n == 3 && ((sw[0] && sw[4] && sw[2]) || (sw[3] && sw[1] && sw[5]))) {
        return 0;
    }
    return 4;
}

static long mm(wn_q16_t v) { return (long)v * 1000 / 65536; }

/* The start postures: every foot at stance height, at its own x along the stroke. */
static void start_postures(wn_agent_t ag[WN_LEG_COUNT], wn_q16_t q[WN_LEG_COUNT][WN_JOINTS])
{
    static const int start_mm[WN_LEG_COUNT] = {30, 0, -30, -10, 20, 0};
    wn_config_t cfg;
    int i;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        wn_mmc_t m;
        wn_vec2_t t;
        wn_config_default(&cfg, (wn_leg_id_t)i);
        wn_agent_init(&ag[i], &cfg);
        t.x = WN_Q16_MILLI(start_mm[i]);
        t.z = wn_neg(cfg.movement.stance_height);
        wn_mmc_init(&m, &cfg.geometry, cfg.geometry.q_rest);
        (void)wn_mmc_inverse(&m, &cfg.geometry, t, 200, 1, q[i]);
    }
}

/* One tick of the six agents on the ideal plant; prev: the states of the last tick. */
static void step_all(wn_agent_t ag[WN_LEG_COUNT], wn_q16_t q[WN_LEG_COUNT][WN_JOINTS],
                     const wn_leg_state_t prev[WN_LEG_COUNT], int first, wn_ms_t now,
                     const wn_body_command_t *cmd, wn_agent_output_t out[WN_LEG_COUNT])
{
    int i, j;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        wn_sensors_t s;
        wn_neighbour_table_t nb;
        const wn_vec2_t f = wn_dk_foot(&ag[i].cfg.geometry, q[i]);
        memset(&nb, 0, sizeof(nb));
        for (j = 0; j < WN_LEG_COUNT; j++) {
            nb.leg[j].state = prev[j];
            nb.leg[j].valid = (uint8_t)(!first && j != i);
        }
        memcpy(s.joint_angle, q[i], sizeof(s.joint_angle));
        s.ground_contact =
            f.z <= wn_add(wn_neg(ag[i].cfg.movement.stance_height), WN_Q16_MILLI(1) / 2);
        wn_agent_step(&ag[i], now, &s, cmd, &nb, &out[i]);
    }
}

/* The gait line of the last second: share of ticks per footfall class, then cleared. */
static void print_gait(wn_ms_t now, int cls[5], int min_down)
{
    static const char *const cls_name[5] = {"tripod", "tetrapod", "wave", "all_down", "other"};
    int j;
    printf("t=%5.2fs  gait:", (double)(now + 10u) / 1000.0);
    for (j = 0; j < 5; j++) {
        if (cls[j]) {
            printf(" %s %d%%", cls_name[j], cls[j]);
        }
        cls[j] = 0;
    }
    printf("  (fewest legs down %d)\n", min_down);
}

int main(int argc, char **argv)
{
    static wn_agent_t ag[WN_LEG_COUNT];
    wn_q16_t q[WN_LEG_COUNT][WN_JOINTS];
    wn_leg_state_t prev[WN_LEG_COUNT];
    int last[WN_LEG_COUNT] = {0}, cls[5] = {0}, i, k, min_down = WN_LEG_COUNT;
    const int quiet = argc > 1 && strcmp(argv[1], "-q") == 0;

    memset(prev, 0, sizeof prev); /* not read at the first tick (no neighbour valid yet) */
    start_postures(ag, q);
    printf("walknet demo: 6 agents, ideal kinematic plant, 10 ms ticks\n");
    for (k = 0; k < 2500; k++) {
        const wn_ms_t now = (wn_ms_t)k * 10u;
        wn_body_command_t cmd;
        wn_agent_output_t out[WN_LEG_COUNT];
        int sw[WN_LEG_COUNT], n, down;
        cmd.walk = now < 20000u;
        cmd.speed = now < 10000u ? WN_Q16_MILLI(50) : WN_Q16_MILLI(250);
        if (now == 0u || now == 10000u || now == 20000u) {
            printf("t=%5.2fs  command walk=%d v=%ld mm/s\n", (double)now / 1000.0, cmd.walk,
                   mm(cmd.speed));
        }
        step_all(ag, q, prev, k == 0, now, &cmd, out);
        for (i = 0; i < WN_LEG_COUNT; i++) {
            memcpy(q[i], out[i].joint_target, sizeof(q[i]));
            prev[i] = out[i].own;
            sw[i] = out[i].own.swing;
            if (sw[i] != last[i] && !quiet && (now % 10000u) < 3000u) {
                printf("t=%5.2fs  %s %-9s foot x=%4ld mm  PEP=%4ld mm  AEP=%4ld mm\n",
                       (double)now / 1000.0, wn_leg_name((wn_leg_id_t)i),
                       sw[i] ? "lift-off" : "touchdown", mm(out[i].own.foot_x),
                       mm(out[i].own.pep_x), mm(out[i].aep_x));
            }
            last[i] = sw[i];
        }
        cls[classify(sw, &n)]++;
        down = WN_LEG_COUNT - n;
        min_down = down < min_down ? down : min_down;
        if (k % 100 == 99) {
            print_gait(now, cls, min_down);
            min_down = WN_LEG_COUNT;
        }
    }
    for (i = 0; i < WN_LEG_COUNT; i++) {
        printf("%s: %lu steps\n", wn_leg_name((wn_leg_id_t)i), (unsigned long)ag[i].steps);
    }
    return 0;
}
