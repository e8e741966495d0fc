/*
 * walknet/agent.h - one leg agent: the whole controller of one leg (Figs 4a, 5).
 *
 * One tick, as data: joint sensors -> direct kinematics (Fig 4b) -> foot position;
 * neighbour table -> coordination (rules 1-4) -> PEP, AEP; foot position and
 * thresholds -> PEP/AEP sensory units -> state net (Fig 3) -> low-pass -> leg
 * movement (velocity x, height z, return stroke to ground contact) -> tarsus target
 * -> MMC inverse kinematics -> joint targets. All state lives in wn_agent_t: no heap,
 * no globals but constant tables, and wn_agent_step() depends on nothing else.
 */
#ifndef WALKNET_AGENT_H
#define WALKNET_AGENT_H

#include "walknet/config.h"
#include "walknet/coordination.h"
#include "walknet/kinematics.h"
#include "walknet/leg_movement.h"
#include "walknet/state_net.h"
#include "walknet/types.h"

typedef struct {
    wn_config_t cfg;
    wn_state_net_t net;
    wn_coordination_t coord;
    wn_leg_movement_t move;
    wn_mmc_t mmc;
    wn_vec2_t foot;              /* measured tarsus position of this tick */
    uint8_t ground_contact;
    uint8_t started;             /* the first step initialises from the sensors */
    wn_ms_t touchdown_ms;        /* time of the last start of stance */
    uint32_t steps;              /* completed return strokes */
    wn_ms_t liftoff_ms;          /* time of the last start of the return stroke */
    wn_vec2_t liftoff_foot;      /* measured foot there, m: a held leg's foot stays there */
    uint8_t left_ground;         /* the foot has been off the ground in this return stroke */
    uint8_t after_block;         /* this power stroke began by giving up a blocked return stroke */
    wn_q16_t block_x;            /* foot x where it was given up, m */
    uint8_t yielded;             /* ticks waited in a row for a sender about to lift (r1_yield) */
    wn_q16_t last_gap;           /* foot_x - pep_x of the last tick, m (what it broadcast) */
    wn_q16_t joint_target[WN_JOINTS]; /* last joint targets, rad */
} wn_agent_t;

typedef struct {
    wn_q16_t joint_target[WN_JOINTS]; /* rad */
    wn_leg_state_t own;               /* to broadcast (LEG_STATE) */
    wn_q16_t aep_x;                   /* current AEP, m (diagnostics) */
    wn_vec2_t foot_target;            /* tarsus target of this tick, m */
    uint8_t mmc_iterations;           /* used this tick */
} wn_agent_output_t;

/* Copy the config and clear the state; the first wn_agent_step() starts from the
 * sensors (on the ground: power stroke; in the air: return stroke). */
void wn_agent_init(wn_agent_t *a, const wn_config_t *cfg);
/*
 * One control tick at time now (ms). cmd->walk == 0: no new return stroke starts, a
 * return stroke in progress finishes, then the leg holds (v = 0). nb: the neighbours'
 * last broadcast states (own entry ignored; valid == 0 means no influence).
 */
void wn_agent_step(wn_agent_t *a, wn_ms_t now, const wn_sensors_t *sensors,
                   const wn_body_command_t *cmd, const wn_neighbour_table_t *nb,
                   wn_agent_output_t *out);

#endif
