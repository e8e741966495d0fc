/*
 * node_port.c - run one leg node through a platform port (walknet/port.h): drain the
 * receiver, step, send. For a board's main loop or the SocketCAN program; the simulator
 * uses the direct API instead. A failed send counts a tx error; the frame is lost (the
 * next tick sends fresh state anyway).
 */
#include "walknet/node.h"
#include "node_internal.h"

#define WN_POLL_RX_MAX 64 /* bound the work of one tick: a babbling node cannot starve us */

void wn_node_poll(wn_node_t *n, const wn_port_t *port, const wn_sensors_t *sensors)
{
    wn_can_frame_t f;
    int i;
    wn_ms_t now = port->now_ms(port->ctx);
    for (i = 0; i < WN_POLL_RX_MAX && port->receive(port->ctx, &f) == 1; i++) {
        (void)wn_node_receive(n, now, &f);
    }
    wn_node_step(n, now, sensors);
    while (wn_node_tx_pop(n, &f)) {
        if (port->send(port->ctx, &f) < 0) {
            wn_node_count(&n->tx_errors);
        }
    }
}
