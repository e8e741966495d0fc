/*
 * node_step.c - one control tick of a leg node (the loop of Fig 4a around the agent):
 * links aged -> the agent stepped with the neighbour table and the body command (or,
 * while an emergency stop is latched, not stepped and the joints held) -> own LEG_STATE
 * and due HEARTBEAT / DIAGNOSTICS queued. Time in ms; heartbeat every 100 ms and
 * diagnostics every 1000 ms (the DBC's GenMsgCycleTime, taken from the generated codec).
 * A step later than 1.5 control periods after the previous one counts as an overrun.
 */
#include "walknet/node.h"
#include "walknet_dbc.h"
#include "node_internal.h"

static void update_state(wn_node_t *n)
{
    if (n->estop) {
        n->state = WN_NODE_FAULT;
    } else if (n->body_valid && n->cmd.walk) {
        n->state = WN_NODE_WALKING;
    } else {
        n->state = WN_NODE_STANDBY;
    }
}

/* Frames of the last tick that the caller did not collect are stale: count and drop
 * them, except an EMERGENCY_STOP, which must still go out. */
static void drop_uncollected(wn_node_t *n)
{
    unsigned i, kept = 0;
    for (i = 0; i < n->tx_count; i++) {
        if (WN_CAN_ID_FN(n->tx[i].id) == WN_CAN_FN_EMERGENCY_STOP) {
            n->tx[kept++] = n->tx[i];
        } else {
            wn_node_count(&n->tx_errors);
        }
    }
    n->tx_count = (uint8_t)kept;
}

static int due(wn_ms_t now, wn_ms_t at)
{
    return (int32_t)(now - at) >= 0; /* wrap-safe */
}

void wn_node_step(wn_node_t *n, wn_ms_t now, const wn_sensors_t *sensors)
{
    unsigned i;
    wn_ms_t period = n->cfg.movement.control_period_ms ? n->cfg.movement.control_period_ms : 10u;
    if (n->node_id == 0u) {
        return; /* wn_node_init rejected the leg: an inert node steps nothing, sends nothing */
    }
    drop_uncollected(n);
    if (n->stepped && (wn_ms_t)(now - n->last_step_ms) > period + period / 2u) {
        wn_node_count(&n->overruns);
    }
    wn_node_update_links(n, now);
    if (n->estop) {
        /* Stopped: the joints hold, and what the leg broadcasts is what it senses now (the
         * foot by direct kinematics, Fig 4b), not the state of the tick it stopped in, so
         * that its neighbours see a leg that stands where it is. */
        const wn_vec2_t foot = wn_dk_foot(&n->cfg.geometry, sensors->joint_angle);
        const wn_ms_t since = (wn_ms_t)(now - n->agent.touchdown_ms);
        for (i = 0; i < WN_JOINTS; i++) {
            n->out.joint_target[i] = n->hold[i];
        }
        n->out.own.swing = 0; /* a stopped leg makes no return stroke, whatever it was doing */
        n->out.own.ground_contact = (uint8_t)(sensors->ground_contact ? 1u : 0u);
        n->out.own.foot_x = foot.x;
        n->out.own.foot_z = foot.z;
        n->out.own.pep_x = n->cfg.movement.pep_x;
        n->out.own.ms_since_touchdown = (n->agent_ready && since < WN_MS_SINCE_TOUCHDOWN_MAX)
                                            ? (uint16_t)since
                                            : WN_MS_SINCE_TOUCHDOWN_MAX;
    } else {
        if (!n->agent_ready) {
            wn_agent_init(&n->agent, &n->cfg);
            n->agent_ready = 1;
        }
        wn_agent_step(&n->agent, now, sensors, &n->cmd, &n->nb, &n->out);
    }
    for (i = 0; i < WN_JOINTS; i++) {
        n->last_q[i] = sensors->joint_angle[i];
    }
    n->last_gc = (uint8_t)(sensors->ground_contact ? 1u : 0u);
    update_state(n);
    wn_node_queue_leg_state(n);
    if (!n->stepped) {
        n->next_heartbeat_ms = now;
        n->next_diag_ms = now + WALKNET_DBC_DIAGNOSTICS_L1_CYCLE_TIME_MS;
    }
    if (due(now, n->next_heartbeat_ms)) {
        wn_node_queue_heartbeat(n, now);
        n->next_heartbeat_ms += WALKNET_DBC_HEARTBEAT_L1_CYCLE_TIME_MS;
        if (due(now, n->next_heartbeat_ms)) { /* fell behind: do not send a burst */
            n->next_heartbeat_ms = now + WALKNET_DBC_HEARTBEAT_L1_CYCLE_TIME_MS;
        }
    }
    if (due(now, n->next_diag_ms)) {
        wn_node_queue_diagnostics(n);
        n->next_diag_ms += WALKNET_DBC_DIAGNOSTICS_L1_CYCLE_TIME_MS;
        if (due(now, n->next_diag_ms)) {
            n->next_diag_ms = now + WALKNET_DBC_DIAGNOSTICS_L1_CYCLE_TIME_MS;
        }
    }
    n->stepped = 1;
    n->last_step_ms = now;
}

void wn_node_latch_estop(wn_node_t *n, uint8_t reason, uint8_t source)
{
    unsigned i;
    if (n->estop) {
        return; /* the first stop's reason and source are kept */
    }
    n->estop = 1;
    n->estop_reason = reason;
    n->estop_source = source;
    for (i = 0; i < WN_JOINTS; i++) {
        n->hold[i] = n->last_q[i]; /* hold where the leg is now */
    }
}

void wn_node_request_estop(wn_node_t *n, uint8_t reason)
{
    if (!walknet_dbc_emergency_stop_l1_reason_is_in_range(reason)) {
        /* A stop is never lost to a bad argument, but our frame must be one that the others
         * accept (they drop a REASON outside the DBC range): an unknown reason is a fault of
         * this node. */
        reason = WALKNET_DBC_EMERGENCY_STOP_L1_REASON_NODE_FAULT_CHOICE;
    }
    wn_node_latch_estop(n, reason, n->node_id);
    n->state = WN_NODE_FAULT;
    wn_node_queue_estop(n, reason);
}
