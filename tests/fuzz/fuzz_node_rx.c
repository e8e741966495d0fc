/*
 * fuzz_node_rx.c - libFuzzer harness over the receive path of one leg node (walknet/node.h):
 * arbitrary frames (any id, flags, DLC, payload, stamped before or after the step's clock)
 * interleaved with wn_node_step (raw or ideal-servo sensors, any time step, clock jumps),
 * wn_node_poll through a port fed from the input, and requested emergency stops.
 *
 * Input: byte 0 picks the leg (6, 7 = not a leg: wn_node_init must refuse it and the node
 * must stay silent), bytes 1-4 the start time (so the ms clock wraps), then operations, one
 * byte each plus their arguments (fuzz_input.h: reads past the end are 0).
 *
 * Rules checked after every operation (abort on violation):
 *   - every frame fed is accounted for once: rx_ok + filtered + drops == frames fed;
 *   - what the agent is given is inside its ranges: walk 0/1, speed 0 when standing and in
 *     WN_SPEED_MIN..WN_SPEED_MAX when walking, neighbour entries 0/1 and not older than the
 *     staleness limit while valid;
 *   - the outputs: joint targets inside the joint limits (or, e-stop latched, the hold),
 *     swing and ground contact 0/1, PEP <= AEP - min_step and PEP >= pep_min_x;
 *   - every frame the node sends has a DBC id with its own node id, the DBC length, no
 *     flags, and a second node (another leg) that hears it drops it for no reason but ALIVE;
 *   - a node that refused its leg sends nothing and stays in FAULT.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_input.h"
#include "walknet/node.h"

static wn_node_t node, observer; /* large: not on the stack */
static uint32_t frames_fed;

static uint32_t node_counted(const wn_node_t *n)
{
    uint32_t s = n->rx_ok + n->filtered;
    unsigned r;
    for (r = 0; r < WN_DROP_REASONS; r++) {
        s += n->drops[r];
    }
    return s;
}

/* A frame from the input: mostly 11-bit ids, sometimes anything; sometimes built to look
 * right (a DBC function and node, the DBC length) so that the checks behind the DLC run. */
static void read_frame(fuzz_in_t *in, uint8_t op, wn_can_frame_t *f)
{
    static const uint32_t fns[] = {WN_CAN_FN_EMERGENCY_STOP, WN_CAN_FN_BODY_COMMAND,
                                   WN_CAN_FN_LEG_STATE, WN_CAN_FN_DIAGNOSTICS, WN_CAN_FN_HEARTBEAT};
    unsigned i;
    memset(f, 0, sizeof *f);
    if (op & 0x20u) {
        const uint8_t sel = fuzz_u8(in);
        int dlc;
        f->id = WN_CAN_ID(fns[(sel & 0x0Fu) % 5u], sel >> 4);
        dlc = wn_can_expected_dlc(f->id);
        f->dlc = (uint8_t)(dlc >= 0 ? dlc : 8);
    } else {
        f->id = (op & 0x08u) ? fuzz_u32(in) : (uint32_t)(fuzz_u16(in) & 0x7FFu);
        f->dlc = fuzz_u8(in);
    }
    f->flags = (op & 0x10u) ? fuzz_u8(in) : 0u;
    for (i = 0; i < WN_CAN_MAX_DLC; i++) {
        f->data[i] = fuzz_u8(in);
    }
}

static void check_state(const wn_config_t *cfg, int inert)
{
    unsigned i;
    FUZZ_CHECK(node_counted(&node) == frames_fed);
    FUZZ_CHECK(node.estop <= 1u && node.body_valid <= 1u);
    FUZZ_CHECK(node.cmd.walk <= 1u);
    FUZZ_CHECK(!node.cmd.walk || node.body_valid);
    if (node.cmd.walk) {
        FUZZ_CHECK(node.cmd.speed >= WN_SPEED_MIN && node.cmd.speed <= WN_SPEED_MAX);
    } else {
        FUZZ_CHECK(node.cmd.speed == 0);
    }
    for (i = 0; i < WN_LEG_COUNT; i++) {
        const wn_neighbour_t *e = &node.nb.leg[i];
        FUZZ_CHECK(e->valid <= 1u && e->state.swing <= 1u && e->state.ground_contact <= 1u);
    }
    FUZZ_CHECK((unsigned)node.state <= (unsigned)WN_NODE_FAULT);
    FUZZ_CHECK(node.tx_count <= WN_NODE_TX_QUEUE);
    if (inert) {
        FUZZ_CHECK(node.state == WN_NODE_FAULT && node.tx_count == 0u && !node.agent_ready);
    }
    (void)cfg;
}

/* After a step: the outputs, the neighbour ages, and every frame sent. */
static void check_step(const wn_config_t *cfg, wn_ms_t now, int inert)
{
    wn_can_frame_t f;
    unsigned i;
    check_state(cfg, inert);
    if (inert) {
        FUZZ_CHECK(!wn_node_tx_pop(&node, &f));
        return;
    }
    FUZZ_CHECK(node.estop ? node.state == WN_NODE_FAULT : node.state != WN_NODE_FAULT);
    for (i = 0; i < WN_LEG_COUNT; i++) {
        const wn_neighbour_t *e = &node.nb.leg[i];
        FUZZ_CHECK(!e->valid || e->age_ms <= cfg->stale_after_ms);
    }
    FUZZ_CHECK(node.out.own.swing <= 1u && node.out.own.ground_contact <= 1u);
    for (i = 0; i < WN_JOINTS; i++) {
        if (node.estop) {
            FUZZ_CHECK(node.out.joint_target[i] == node.hold[i]);
        } else {
            FUZZ_CHECK(node.out.joint_target[i] >= cfg->geometry.joint_min[i]);
            FUZZ_CHECK(node.out.joint_target[i] <= cfg->geometry.joint_max[i]);
        }
    }
    if (!node.estop) {
        FUZZ_CHECK(node.out.own.pep_x <= node.out.aep_x - cfg->coordination.min_step);
        FUZZ_CHECK(node.out.own.pep_x >= cfg->coordination.pep_min_x);
    }
    while (wn_node_tx_pop(&node, &f)) {
        unsigned r;
        FUZZ_CHECK(wn_can_id_known(f.id));
        FUZZ_CHECK(WN_CAN_ID_NODE(f.id) == node.node_id);
        FUZZ_CHECK((int)f.dlc == wn_can_expected_dlc(f.id));
        FUZZ_CHECK(f.flags == 0u);
        (void)wn_node_receive(&observer, now, &f);
        for (r = 0; r < WN_DROP_REASONS; r++) {
            FUZZ_CHECK(r == WN_DROP_ALIVE || observer.drops[r] == 0u);
        }
    }
}

/* The port of wn_node_poll: frames come from the input, sends go nowhere (or fail). */
typedef struct {
    fuzz_in_t *in;
    unsigned pending;
    wn_ms_t now;
    uint8_t op;
    uint8_t fail_send;
} fuzz_port_t;

static int port_send(void *ctx, const wn_can_frame_t *f)
{
    const fuzz_port_t *p = ctx;
    FUZZ_CHECK(wn_can_id_known(f->id) && WN_CAN_ID_NODE(f->id) == node.node_id);
    return p->fail_send ? -1 : 0;
}

static int port_receive(void *ctx, wn_can_frame_t *f)
{
    fuzz_port_t *p = ctx;
    if (p->pending == 0u) {
        return 0;
    }
    p->pending--;
    read_frame(p->in, p->op, f);
    frames_fed++;
    return 1;
}

static wn_ms_t port_now(void *ctx)
{
    return ((const fuzz_port_t *)ctx)->now;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    wn_config_t cfg, ocfg;
    wn_sensors_t s;
    const uint8_t leg = (uint8_t)(fuzz_u8(&in) % 8u);
    wn_ms_t now = fuzz_u32(&in);
    unsigned i, ops = 0;
    int inert;

    wn_config_default(&cfg, (wn_leg_id_t)(leg % WN_LEG_COUNT));
    cfg.leg = (wn_leg_id_t)leg;
    inert = wn_node_init(&node, &cfg, now) != 0;
    FUZZ_CHECK(inert == (leg >= WN_LEG_COUNT));
    FUZZ_CHECK(!inert || (node.node_id != WN_NODE_ID_BODY && node.state == WN_NODE_FAULT));
    wn_config_default(&ocfg, (wn_leg_id_t)((leg + 1u) % WN_LEG_COUNT));
    FUZZ_CHECK(wn_node_init(&observer, &ocfg, now) == 0);
    frames_fed = 0;
    for (i = 0; i < WN_JOINTS; i++) {
        s.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    s.ground_contact = 1;

    while (fuzz_more(&in) && ops++ < 4096u) {
        const uint8_t op = fuzz_u8(&in);
        switch (op & 7u) {
        case 0: case 1: case 2: { /* a frame, stamped up to 128 ms before or after now */
            wn_can_frame_t f;
            wn_rx_result_t r;
            read_frame(&in, op, &f);
            r = wn_node_receive(&node, now + (wn_ms_t)(int32_t)(int8_t)fuzz_u8(&in), &f);
            frames_fed++;
            FUZZ_CHECK(r == WN_RX_ACCEPTED || r == WN_RX_FILTERED || r == WN_RX_DROPPED);
            check_state(&cfg, inert);
            break;
        }
        case 3: case 4: /* a step, dt 0..255 ms */
            now += fuzz_u8(&in);
            if (op & 0x08u) { /* raw sensors: anything */
                for (i = 0; i < WN_JOINTS; i++) {
                    s.joint_angle[i] = (wn_q16_t)fuzz_u32(&in);
                }
                s.ground_contact = fuzz_u8(&in);
            }
            wn_node_step(&node, now, &s);
            check_step(&cfg, now, inert);
            if (!(op & 0x08u)) { /* ideal servo; the foot touches when not swinging */
                for (i = 0; i < WN_JOINTS; i++) {
                    s.joint_angle[i] = node.out.joint_target[i];
                }
                s.ground_contact = (uint8_t)((node.out.own.swing ? 0u : 1u) ^ ((op >> 4) & 1u));
            }
            break;
        case 5: { /* a poll through a port: up to 7 frames, then a step, then the sends */
            fuzz_port_t p;
            wn_port_t port;
            p.in = &in;
            p.op = op;
            p.pending = (op >> 5) & 7u;
            p.fail_send = (uint8_t)((op >> 4) & 1u);
            now += fuzz_u8(&in);
            p.now = now;
            port.ctx = &p;
            port.send = port_send;
            port.receive = port_receive;
            port.now_ms = port_now;
            wn_node_poll(&node, &port, &s);
            check_state(&cfg, inert);
            FUZZ_CHECK(node.tx_count == 0u);
            break;
        }
        case 6: /* this leg asks for an emergency stop, with any reason */
            wn_node_request_estop(&node, fuzz_u8(&in));
            FUZZ_CHECK(node.estop == 1u && node.state == WN_NODE_FAULT);
            check_state(&cfg, inert);
            break;
        default: /* the clock jumps (it may wrap) */
            now += fuzz_u32(&in);
            break;
        }
    }
    return 0;
}
