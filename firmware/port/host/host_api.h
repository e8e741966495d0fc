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
/*
 * What one tick of a leg gives the simulator: the seam between the harness and a firmware
 * backend, defined here once. cffi reads this struct (host_sim/walknet_sim/firmware.py
 * derives the field order and offsets from it), the emulated-board backend
 * (host_sim/walknet_sim/board/) fills the same record from what a board puts out (PWM and
 * its LEG_STATE frame). Every field is int32_t, so that Python can read the record as one
 * array of words; wn_host_sizeof("wn_host_out_t") proves the layout.
 */
typedef struct {
    int32_t joint_target[3]; /* servo targets, Q16 rad (alpha, beta, gamma) */
    int32_t swing;           /* 1 = return stroke */
    int32_t ground_contact;  /* the leg's own ground contact, 0/1 */
    int32_t foot_x;          /* foot position in the leg frame, Q16 m */
    int32_t foot_z;          /* Q16 m */
    int32_t pep_x;           /* posterior extreme position of the power stroke, Q16 m */
    int32_t aep_x;           /* anterior extreme position, Q16 m */
    int32_t estop;           /* 1 = emergency stop latched */
} wn_host_out_t;
/* Feed count packed frames received at time now; returns how many were accepted. */
uint32_t wn_host_receive_packed(wn_node_t *n, uint32_t now, const uint8_t *buf, uint32_t count);
/*
 * Step with the sensors (joint angles Q16 rad, ground contact 0/1), then write the outputs
 * to *out and the queued frames to tx (packed, at most tx_max). Returns the number of
 * frames written.
 */
uint32_t wn_host_step(wn_node_t *n, uint32_t now, int32_t q0, int32_t q1, int32_t q2, uint8_t gc,
                      wn_host_out_t *out, uint8_t *tx, uint32_t tx_max);

#endif
