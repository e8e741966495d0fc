/*
 * host_api.h - what the host library adds for the Python binding (host_sim/walknet_sim/
 * firmware.py): the sizes of the public structs as the compiler laid them out, so that
 * the binding can prove its cdefs (made from the real headers) match the library.
 */
#ifndef WALKNET_HOST_API_H
#define WALKNET_HOST_API_H

#include <stddef.h>
#include <stdint.h>
#include "walknet/node.h"

/* sizeof of a public type by name ("wn_node_t", "wn_config_t", ...); 0 if unknown. */
size_t wn_host_sizeof(const char *type_name);
/* offsetof the neighbour table and the agent output in wn_node_t (layout spot checks). */
size_t wn_host_node_offset(const char *field_name);
/* The speed commands the defaults support (WN_SPEED_MIN, WN_SPEED_MAX of config.h), Q16 m/s:
 * macros do not cross the cffi boundary, so the simulator asks here. */
void wn_host_speed_range(int32_t *min_q16, int32_t *max_q16);


/*
 * The simulator's fast path (host_tick.c): one call per node and tick instead of one per
 * frame and field, so that the Python harness costs less than the physics it drives.
 * Frames travel as packed 16-byte records: id (uint32 little endian), flags, dlc, 2 bytes
 * padding, data[8].
 */
#define WN_HOST_FRAME_BYTES 16u
#define WN_HOST_OUT_WORDS 10u
/* Feed count packed frames received at time now; returns how many were accepted. */
uint32_t wn_host_receive_packed(wn_node_t *n, uint32_t now, const uint8_t *buf, uint32_t count);
/*
 * Step with the sensors (joint angles Q16 rad, ground contact 0/1), then write the outputs
 * to out[WN_HOST_OUT_WORDS]: joint targets 0..2 (Q16 rad), swing, ground contact, foot x,
 * foot z, PEP x, AEP x (Q16 m), estop; and the queued frames to tx (packed, at most
 * tx_max). Returns the number of frames written.
 */
uint32_t wn_host_step(wn_node_t *n, uint32_t now, int32_t q0, int32_t q1, int32_t q2, uint8_t gc,
                      int32_t *out, uint8_t *tx, uint32_t tx_max);

#endif
