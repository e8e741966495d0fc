/*
 * walknet/port.h - what a platform supplies to run one leg node (libcanard style).
 *
 * The node layer (node.h) never touches hardware: a port gives it three functions, a
 * frame sender, a frame receiver and a millisecond clock, plus an opaque context
 * pointer. The host library (firmware/port/host), the SocketCAN program
 * (firmware/port/socketcan) and a board's CAN driver each fill one wn_port_t.
 * Frames are classic CAN: 11-bit ids (29-bit frames are never sent and are dropped on
 * receipt), 0..8 data bytes.
 */
#ifndef WALKNET_PORT_H
#define WALKNET_PORT_H

#include <stdint.h>
#include "walknet/fixed.h"

#define WN_CAN_FLAG_EXTENDED 0x01u /* 29-bit identifier */
#define WN_CAN_FLAG_RTR 0x02u      /* remote request (no data) */
#define WN_CAN_MAX_DLC 8u

typedef struct {
    uint32_t id;     /* 11-bit identifier (29-bit if WN_CAN_FLAG_EXTENDED) */
    uint8_t dlc;     /* data length, 0..8 */
    uint8_t flags;   /* WN_CAN_FLAG_* */
    uint8_t data[WN_CAN_MAX_DLC];
} wn_can_frame_t;

typedef struct {
    void *ctx; /* the driver's own state */
    /* Queue one frame for transmission: 0 = queued, < 0 = not sent (bus off, queue full). */
    int (*send)(void *ctx, const wn_can_frame_t *frame);
    /* Take one received frame: 1 = frame written, 0 = none pending, < 0 = driver error. */
    int (*receive)(void *ctx, wn_can_frame_t *frame);
    /* Monotonic time in ms (wraps after 49 days; the node uses differences only). */
    wn_ms_t (*now_ms)(void *ctx);
} wn_port_t;

#endif /* WALKNET_PORT_H */
