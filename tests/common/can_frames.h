/*
 * can_frames.h - frames the node tests send, built with the codec generated from the DBC
 * (one builder for every test file, so that a DBC change is followed in one place).
 */
#ifndef WALKNET_TEST_CAN_FRAMES_H
#define WALKNET_TEST_CAN_FRAMES_H

#include <string.h>
#include "walknet/node.h"
#include "walknet_dbc.h"

/* BODY_COMMAND from the body node with raw signal values. */
static inline wn_can_frame_t body_frame(uint8_t walk, uint16_t speed_raw, uint8_t counter)
{
    wn_can_frame_t f;
    struct walknet_dbc_body_command_t m;
    memset(&f, 0, sizeof f);
    m.walk = walk;
    m.speed = speed_raw;
    m.counter = counter;
    f.id = WN_CAN_ID(WN_CAN_FN_BODY_COMMAND, WN_NODE_ID_BODY);
    f.dlc = 3;
    (void)walknet_dbc_body_command_pack(f.data, &m, 8);
    return f;
}

#endif
