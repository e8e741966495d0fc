/*
 * ideal_plant.h - six leg agents on the ideal kinematic plant, one tick at a time (the closed
 * loop of test_walk_kinematic.c and test_mirror.c).
 *
 * The plant: each leg's joint angles are its last joint targets (perfect servos); a leg has
 * ground contact when its foot is at or below -stance_height plus a 0.5 mm switching margin of
 * the contact sensor (the MMC net leaves a small residual). Each tick every agent hears the
 * other legs' broadcast states of the previous tick, as on the bus (from the second tick on).
 * Units: Q16 rad and m, ms.
 */
#ifndef IDEAL_PLANT_H
#define IDEAL_PLANT_H

#include <string.h>

#include "walknet/agent.h"

#define IDEAL_PLANT_TICK_MS 10

typedef struct {
    wn_agent_t agent[WN_LEG_COUNT];
    wn_q16_t q[WN_LEG_COUNT][WN_JOINTS];   /* joint angles = the last joint targets, rad */
    wn_leg_state_t heard[WN_LEG_COUNT];    /* each leg's broadcast of the last tick */
    int have_heard;
    int tick;
} ideal_plant_t;

/* The six agents on cfg, each foot at (x[i], -stance_height), the posture from the firmware's
 * own MMC net relaxed from q_rest. */
static inline void ideal_plant_init(ideal_plant_t *p, const wn_config_t cfg[WN_LEG_COUNT],
                                    const wn_q16_t x[WN_LEG_COUNT])
{
    int i;
    memset(p, 0, sizeof(*p));
    for (i = 0; i < WN_LEG_COUNT; i++) {
        wn_mmc_t m;
        wn_vec2_t t;
        t.x = x[i];
        t.z = -cfg[i].movement.stance_height;
        wn_agent_init(&p->agent[i], &cfg[i]);
        wn_mmc_init(&m, &cfg[i].geometry, cfg[i].geometry.q_rest);
        (void)wn_mmc_inverse(&m, &cfg[i].geometry, t, 200, 1, p->q[i]);
    }
}

/* One tick of all six legs; out[i] is leg i's output. */
static inline void ideal_plant_tick(ideal_plant_t *p, const wn_body_command_t *cmd,
                                    wn_agent_output_t out[WN_LEG_COUNT])
{
    int i, j;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        const wn_config_t *cfg = &p->agent[i].cfg;
        const wn_vec2_t foot = wn_dk_foot(&cfg->geometry, p->q[i]);
        wn_sensors_t s;
        wn_neighbour_table_t nb;
        memset(&nb, 0, sizeof(nb));
        for (j = 0; j < WN_LEG_COUNT; j++) {
            if (j != i && p->have_heard) {
                nb.leg[j].state = p->heard[j];
                nb.leg[j].valid = 1;
                nb.leg[j].age_ms = IDEAL_PLANT_TICK_MS;
            }
        }
        memcpy(s.joint_angle, p->q[i], sizeof(s.joint_angle));
        s.ground_contact = foot.z <= -cfg->movement.stance_height + WN_Q16_MILLI(1) / 2;
        wn_agent_step(&p->agent[i], (wn_ms_t)(p->tick * IDEAL_PLANT_TICK_MS), &s, cmd, &nb, &out[i]);
    }
    for (i = 0; i < WN_LEG_COUNT; i++) {
        memcpy(p->q[i], out[i].joint_target, sizeof(p->q[i]));
        p->heard[i] = out[i].own;
    }
    p->have_heard = 1;
    p->tick++;
}

#endif /* IDEAL_PLANT_H */
