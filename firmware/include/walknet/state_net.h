/*
 * walknet/state_net.h - the state network of one leg (section 2, Figs 2, 3, Table 1).
 *
 * Four units: RS (return stroke), PS (power stroke) are motor units; PEP and AEP
 * are sensory units that report "posterior/anterior extreme position reached".
 * One iteration per control tick: the output vector of the last tick is the input
 * of this one (a recurrent net, Fig 2b), with the sensory units set from the leg.
 * Activations are Q16 (1.0 = 65536). The weights are the ones that the Delta-rule
 * tool (tools/train_state_net.py) learns; see firmware/core/state_net.c.
 * Coding: 0 (off) .. 1 (on) for the excitatory and inhibitory nets, -0.5 .. +0.5 for
 * the mixed net; motor units are clamped to that range, sensory units take the
 * code of the sensor value of this tick.
 */
#ifndef WALKNET_STATE_NET_H
#define WALKNET_STATE_NET_H

#include "walknet/fixed.h"
#include "walknet/config.h"

enum { WN_UNIT_RS = 0, WN_UNIT_PS = 1, WN_UNIT_PEP = 2, WN_UNIT_AEP = 3, WN_UNITS = 4 };

typedef struct {
    wn_state_net_kind_t kind;
    wn_q16_t act[WN_UNITS]; /* outputs of the last iteration */
} wn_state_net_t;

/* Start in power stroke (stance) or return stroke. */
void wn_state_net_init(wn_state_net_t *n, wn_state_net_kind_t kind, int start_in_return_stroke);
/* One iteration with the sensory inputs of this tick (0/1). */
void wn_state_net_step(wn_state_net_t *n, int pep_reached, int aep_reached);
/* 1 when the RS unit wins (return stroke), 0 in power stroke. */
int wn_state_net_in_return_stroke(const wn_state_net_t *n);
/* Motor outputs mapped to 0..1 (for the low-pass and velocity reference). */
wn_q16_t wn_state_net_rs(const wn_state_net_t *n);
wn_q16_t wn_state_net_ps(const wn_state_net_t *n);
/* The weight matrix of a net: w[receiver][sender], Q16. */
const wn_q16_t (*wn_state_net_weights(wn_state_net_kind_t kind))[WN_UNITS];

/* Added by statenet (no change to the functions above): */
/* The tonic input of each unit (Q16): +1 on RS and PS for the inhibitory net of
 * Fig 2 (the "on" signal from higher centres), 0 for the trained nets. */
const wn_q16_t *wn_state_net_bias(wn_state_net_kind_t kind);
/* The activation codes of "off" and "on" for a kind (Q16). */
wn_q16_t wn_state_net_off(wn_state_net_kind_t kind);
wn_q16_t wn_state_net_on(wn_state_net_kind_t kind);
/* Both motor units off (the excitatory and mixed nets then stay off until an impulse). */
void wn_state_net_init_off(wn_state_net_t *n, wn_state_net_kind_t kind);
/* One iteration with an extra input (Q16) on RS and PS in this tick only, e.g. the
 * short switch-on impulse of the paper; wn_state_net_step is this with 0, 0. */
void wn_state_net_step_input(wn_state_net_t *n, int pep_reached, int aep_reached,
                             wn_q16_t ext_rs, wn_q16_t ext_ps);

#endif
