/* node_internal.h - helpers shared by the node layer's files (not a public contract). */
#ifndef WALKNET_NODE_INTERNAL_H
#define WALKNET_NODE_INTERNAL_H

#include "walknet/node.h"

void wn_node_queue_leg_state(wn_node_t *n);
void wn_node_queue_heartbeat(wn_node_t *n, wn_ms_t now);
void wn_node_queue_diagnostics(wn_node_t *n);
void wn_node_queue_estop(wn_node_t *n, uint8_t reason);

#endif
