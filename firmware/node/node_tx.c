/*
 * node_tx.c - the frames one leg node sends (can_protocol/walknet.dbc): LEG_STATE_<leg>
 * every control tick (the broadcast state of Fig 5), HEARTBEAT_<leg> (node state, firmware
 * version, uptime in ms), DIAGNOSTICS_<leg> (drop counters, stale neighbours, overruns,
 * tx errors; the saturating 32-bit counters go out saturated at 255) and EMERGENCY_STOP_<leg>.
 * The transmit queue holds one tick's frames; a full queue counts a tx error.
 */
#include "walknet/node.h"
#include "walknet_dbc.h"
#include "node_internal.h"

static uint8_t sat_u8(uint32_t v)
{
    return (v > 255u) ? (uint8_t)255u : (uint8_t)v;
}

static void queue(wn_node_t *n, uint32_t fn, uint8_t dlc, const uint8_t *data)
{
    wn_can_frame_t *f;
    unsigned i;
    if (n->tx_count >= WN_NODE_TX_QUEUE || n->node_id == 0u) {
        wn_node_count(&n->tx_errors); /* full, or an inert node (init failed) */
        return;
    }
    f = &n->tx[n->tx_count++];
    f->id = WN_CAN_ID(fn, n->node_id);
    f->dlc = dlc;
    f->flags = 0;
    for (i = 0; i < WN_CAN_MAX_DLC; i++) {
        f->data[i] = (i < dlc) ? data[i] : 0u;
    }
}

void wn_node_queue_leg_state(wn_node_t *n)
{
    uint8_t d[8];
    wn_can_pack_leg_state(d, &n->out.own, n->tx_alive);
    n->tx_alive = (uint8_t)((n->tx_alive + 1u) & 0x0Fu);
    queue(n, WN_CAN_FN_LEG_STATE, WALKNET_DBC_LEG_STATE_L1_LENGTH, d);
}

void wn_node_queue_heartbeat(wn_node_t *n, wn_ms_t now)
{
    struct walknet_dbc_heartbeat_l1_t m;
    uint8_t d[8];
    m.state = (uint8_t)n->state;
    m.fw_version = (uint16_t)WN_FW_VERSION;
    m.uptime = (uint32_t)(now - n->boot_ms);
    (void)walknet_dbc_heartbeat_l1_pack(d, &m, sizeof d);
    queue(n, WN_CAN_FN_HEARTBEAT, WALKNET_DBC_HEARTBEAT_L1_LENGTH, d);
}

void wn_node_queue_diagnostics(wn_node_t *n)
{
    struct walknet_dbc_diagnostics_l1_t m;
    uint8_t d[8];
    m.drop_dlc = sat_u8(n->drops[WN_DROP_DLC]);
    m.drop_unknown_id = sat_u8(n->drops[WN_DROP_UNKNOWN_ID]);
    m.drop_range = sat_u8(n->drops[WN_DROP_RANGE]);
    m.drop_alive = sat_u8(n->drops[WN_DROP_ALIVE]);
    m.drop_own_id = sat_u8(n->drops[WN_DROP_OWN_ID]);
    m.stale_neighbours = wn_node_stale_mask(n);
    m.body_stale = (uint8_t)(n->body_valid ? 0u : 1u);
    m.estop_latched = n->estop;
    m.step_overruns = sat_u8(n->overruns);
    m.tx_errors = sat_u8(n->tx_errors);
    (void)walknet_dbc_diagnostics_l1_pack(d, &m, sizeof d);
    queue(n, WN_CAN_FN_DIAGNOSTICS, WALKNET_DBC_DIAGNOSTICS_L1_LENGTH, d);
}

void wn_node_queue_estop(wn_node_t *n, uint8_t reason)
{
    struct walknet_dbc_emergency_stop_l1_t m;
    uint8_t d[8];
    m.stop = 1;
    m.reason = reason;
    (void)walknet_dbc_emergency_stop_l1_pack(d, &m, sizeof d);
    queue(n, WN_CAN_FN_EMERGENCY_STOP, WALKNET_DBC_EMERGENCY_STOP_L1_LENGTH, d);
}

int wn_node_tx_pop(wn_node_t *n, wn_can_frame_t *f)
{
    unsigned i;
    if (n->tx_count == 0u) {
        return 0;
    }
    *f = n->tx[0];
    for (i = 1; i < n->tx_count; i++) {
        n->tx[i - 1u] = n->tx[i];
    }
    n->tx_count--;
    return 1;
}
