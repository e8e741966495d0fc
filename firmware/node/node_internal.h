/* node_internal.h - helpers shared by the node layer's files (not a public contract). */
#ifndef WALKNET_NODE_INTERNAL_H
#define WALKNET_NODE_INTERNAL_H

#include "walknet/node.h"

/* Count one event: every counter of wn_node_t saturates at UINT32_MAX instead of wrapping,
 * so that a count never falls back (the 8-bit DIAGNOSTICS fields saturate at 255 on top). */
static inline void wn_node_count(uint32_t *c)
{
    if (*c != UINT32_MAX) {
        (*c)++;
    }
}

/* Age of a stamp at time now, ms: the wrap-safe difference, 0 if the stamp is later than now
 * (a CAN interrupt may stamp a frame after the loop read its clock for the step). */
static inline wn_ms_t wn_node_age(wn_ms_t now, wn_ms_t stamp)
{
    const wn_ms_t d = (wn_ms_t)(now - stamp);
    return (d > (wn_ms_t)INT32_MAX) ? 0u : d;
}

void wn_node_queue_leg_state(wn_node_t *n);
void wn_node_queue_heartbeat(wn_node_t *n, wn_ms_t now);
void wn_node_queue_diagnostics(wn_node_t *n);
void wn_node_queue_estop(wn_node_t *n, uint8_t reason);
/* Latch the emergency stop (if not latched yet): hold the joints where they were measured
 * in the last step, keep the reason and the node id that stopped us. */
void wn_node_latch_estop(wn_node_t *n, uint8_t reason, uint8_t source);

#endif
