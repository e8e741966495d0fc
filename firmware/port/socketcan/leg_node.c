/*
 * leg_node.c - one Walknet leg node on a Linux SocketCAN interface (vcan0, can0, ...).
 *
 *   walknet-leg-node IFACE LEG [TICKS] [--no-filter]     e.g.  walknet-leg-node vcan0 L2 1000
 *
 * Runs the node layer (walknet/node.h) through a wn_port_t made of a raw CAN socket and
 * CLOCK_MONOTONIC, at the control period of the leg's config (10 ms). The kernel's
 * CAN_RAW_FILTER gets the node's acceptance list, as a board's hardware filter would
 * (--no-filter leaves the socket open to every frame: the control case of the VM test's
 * filter check, docs/socketcan.md). At the end one line on stdout gives the node's counters.
 * There is no plant here: the sensors are an ideal servo (the joint angles of a tick are
 * the targets of the last one, ground contact whenever the leg is in stance), enough to
 * watch the protocol with candump and to drive a leg from a body node on the same bus.
 * Without TICKS it runs until SIGINT or SIGTERM; either signal (with or without TICKS) ends
 * it after the current tick, and the frames its socket still holds are read (and counted)
 * before the counters are printed, so that a test can send frames, wait until they are on
 * the bus and then stop the node, however slowly the node's ticks came.
 * Exit codes: 0 done, 1 usage, 2 no CAN socket (e.g. a kernel without AF_CAN, errno 97),
 * 3 interface not found or not bindable, 4 the kernel refused the filter.
 */
#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "walknet/node.h"

typedef struct {
    int fd;
} sock_ctx_t;

static volatile sig_atomic_t stop_requested;

static void on_stop(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static int sock_send(void *ctx, const wn_can_frame_t *f)
{
    struct can_frame cf;
    memset(&cf, 0, sizeof cf);
    cf.can_id = f->id & CAN_SFF_MASK;
    cf.can_dlc = f->dlc;
    memcpy(cf.data, f->data, f->dlc);
    return (write(((sock_ctx_t *)ctx)->fd, &cf, sizeof cf) == (ssize_t)sizeof cf) ? 0 : -1;
}

static int sock_receive(void *ctx, wn_can_frame_t *f)
{
    struct can_frame cf;
    ssize_t n = read(((sock_ctx_t *)ctx)->fd, &cf, sizeof cf);
    if (n < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -1;
    }
    if (n != (ssize_t)sizeof cf) {
        return 0;
    }
    f->flags = (uint8_t)(((cf.can_id & CAN_EFF_FLAG) ? WN_CAN_FLAG_EXTENDED : 0u) |
                         ((cf.can_id & CAN_RTR_FLAG) ? WN_CAN_FLAG_RTR : 0u));
    f->id = cf.can_id & ((cf.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
    f->dlc = (uint8_t)(cf.can_dlc > 8 ? 8 : cf.can_dlc);
    memcpy(f->data, cf.data, 8);
    return 1;
}

static wn_ms_t mono_ms(void *ctx)
{
    struct timespec ts;
    (void)ctx;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (wn_ms_t)((uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u);
}

static int parse_leg(const char *s)
{
    static const char *names[WN_LEG_COUNT] = {"L1", "L2", "L3", "R1", "R2", "R3"};
    int i;
    for (i = 0; i < WN_LEG_COUNT; i++) {
        if (strcmp(s, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

static int open_socket(const char *ifname, const wn_node_t *n, int filter, int *fd_out)
{
    struct can_filter filters[WN_NODE_ACCEPT_MAX];
    struct sockaddr_can addr;
    struct ifreq ifr;
    unsigned i;
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        fprintf(stderr, "walknet-leg-node: no CAN socket (%s, errno %d): this kernel has no AF_CAN\n",
                strerror(errno), errno);
        return 2;
    }
    for (i = 0; i < n->accept_count; i++) {
        filters[i].can_id = n->accept[i];
        filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (filter && setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters,
                             (socklen_t)(n->accept_count * sizeof filters[0])) < 0) {
        fprintf(stderr, "walknet-leg-node: CAN_RAW_FILTER: %s\n", strerror(errno));
        close(fd);
        return 4;
    }
    memset(&ifr, 0, sizeof ifr);
    strncpy(ifr.ifr_name, ifname, IFNAMSIZ - 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "walknet-leg-node: interface %s: %s\n", ifname, strerror(errno));
        close(fd);
        return 3;
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "walknet-leg-node: bind %s: %s\n", ifname, strerror(errno));
        close(fd);
        return 3;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    *fd_out = fd;
    return 0;
}

int main(int argc, char **argv)
{
    static wn_node_t node;
    wn_config_t cfg;
    wn_sensors_t sensors;
    sock_ctx_t ctx;
    wn_port_t port;
    struct timespec next;
    struct sigaction sa;
    wn_can_frame_t f;
    long ticks, k, n;
    int leg, rc, i, filter = 1;

    if (argc > 3 && strcmp(argv[argc - 1], "--no-filter") == 0) {
        filter = 0;
        argc--;
    }
    if (argc < 3 || argc > 4 || (leg = parse_leg(argv[2])) < 0) {
        fprintf(stderr, "usage: %s IFACE L1|L2|L3|R1|R2|R3 [TICKS] [--no-filter]\n", argv[0]);
        return 1;
    }
    ticks = (argc > 3) ? strtol(argv[3], NULL, 10) : -1;
    wn_config_default(&cfg, (wn_leg_id_t)leg);
    port.ctx = &ctx;
    port.send = sock_send;
    port.receive = sock_receive;
    port.now_ms = mono_ms;
    if (wn_node_init(&node, &cfg, mono_ms(NULL)) != 0) {
        fprintf(stderr, "%s: leg %d is not a leg\n", argv[0], leg);
        return 1;
    }
    rc = open_socket(argv[1], &node, filter, &ctx.fd);
    if (rc != 0) {
        return rc;
    }
    for (i = 0; i < WN_JOINTS; i++) {
        sensors.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    sensors.ground_contact = 1;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop; /* no SA_RESTART: the signal cuts the tick's sleep short */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (k = 0; (ticks < 0 || k < ticks) && !stop_requested; k++) {
        wn_node_poll(&node, &port, &sensors);
        for (i = 0; i < WN_JOINTS; i++) { /* ideal servo */
            sensors.joint_angle[i] = node.out.joint_target[i];
        }
        sensors.ground_contact = (uint8_t)(node.out.own.swing ? 0u : 1u);
        next.tv_nsec += (long)cfg.movement.control_period_ms * 1000000L;
        while (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            next.tv_sec++;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    }
    /* stopped by a signal: what the socket still holds is read and counted (bounded, in case
       another node keeps sending), not left unread */
    for (n = 0; stop_requested && n < 100000L && sock_receive(&ctx, &f) == 1; n++) {
        (void)wn_node_receive(&node, mono_ms(NULL), &f);
    }
    /* drops in wn_drop_reason_t order: dlc/unknown_id/range/alive/own_id */
    printf("walknet-leg-node %s: %ld ticks, rx ok %u, filtered %u, drops %u/%u/%u/%u/%u, tx errors %u, "
           "overruns %u, stale events %u\n",
           argv[2], k, (unsigned)node.rx_ok, (unsigned)node.filtered, (unsigned)node.drops[0],
           (unsigned)node.drops[1], (unsigned)node.drops[2], (unsigned)node.drops[3],
           (unsigned)node.drops[4], (unsigned)node.tx_errors, (unsigned)node.overruns,
           (unsigned)node.stale_events);
    close(ctx.fd);
    return 0;
}
