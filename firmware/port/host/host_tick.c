/*
 * host_tick.c - the simulator's fast path into one leg node (see host_api.h).
 *
 * The same wn_node_receive / wn_node_step / wn_node_tx_pop calls that a board makes,
 * batched so that Python crosses into C twice per node and tick. Host only.
 */
#include <string.h>
#include "host_api.h"

static void unpack_frame(const uint8_t *p, wn_can_frame_t *f)
{
    f->id = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
    f->flags = p[4];
    f->dlc = p[5];
    memcpy(f->data, p + 8, WN_CAN_MAX_DLC);
}

static void pack_frame(const wn_can_frame_t *f, uint8_t *p)
{
    p[0] = (uint8_t)(f->id & 0xFFu);
    p[1] = (uint8_t)((f->id >> 8) & 0xFFu);
    p[2] = (uint8_t)((f->id >> 16) & 0xFFu);
    p[3] = (uint8_t)((f->id >> 24) & 0xFFu);
    p[4] = f->flags;
    p[5] = f->dlc;
    p[6] = 0;
    p[7] = 0;
    memcpy(p + 8, f->data, WN_CAN_MAX_DLC);
}

uint32_t wn_host_receive_packed(wn_node_t *n, uint32_t now, const uint8_t *buf, uint32_t count)
{
    uint32_t i, accepted = 0;
    wn_can_frame_t f;
    for (i = 0; i < count; i++) {
        unpack_frame(buf + (size_t)i * WN_HOST_FRAME_BYTES, &f);
        if (wn_node_receive(n, now, &f) == WN_RX_ACCEPTED) {
            accepted++;
        }
    }
    return accepted;
}

uint32_t wn_host_step(wn_node_t *n, uint32_t now, int32_t q0, int32_t q1, int32_t q2, uint8_t gc,
                      wn_host_out_t *out, uint8_t *tx, uint32_t tx_max)
{
    wn_sensors_t s;
    wn_can_frame_t f;
    uint32_t k = 0;
    s.joint_angle[0] = q0;
    s.joint_angle[1] = q1;
    s.joint_angle[2] = q2;
    s.ground_contact = gc;
    wn_node_step(n, now, &s);
    out->joint_target[0] = n->out.joint_target[0];
    out->joint_target[1] = n->out.joint_target[1];
    out->joint_target[2] = n->out.joint_target[2];
    out->swing = n->out.own.swing;
    out->ground_contact = n->out.own.ground_contact;
    out->foot_x = n->out.own.foot_x;
    out->foot_z = n->out.own.foot_z;
    out->pep_x = n->out.own.pep_x;
    out->aep_x = n->out.aep_x;
    out->estop = n->estop;
    while (k < tx_max && wn_node_tx_pop(n, &f)) {
        pack_frame(&f, tx + (size_t)k * WN_HOST_FRAME_BYTES);
        k++;
    }
    return k;
}
