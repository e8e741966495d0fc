/*
 * fuzz_codec.c - libFuzzer harness over the codec generated from can_protocol/walknet.dbc
 * ($(BUILD)/gen/walknet_dbc.c, mk/can.mk) and the node's scaling on top of it
 * (firmware/node/node_codec.c).
 *
 * Input: byte 0 picks a message of the DBC, the rest is its payload, of any length. The
 * list of messages is generated from the codec's header (mk/fuzz.mk writes
 * fuzz_codec_msgs.h), so a message added to the DBC is fuzzed without an edit here.
 *
 * Rules (abort on violation):
 *   - unpack refuses a payload shorter than the DBC length (-EINVAL) and never reads past
 *     the given size (ASan), pack refuses a buffer too short;
 *   - unpack -> pack keeps exactly the signal bits of the payload (no bit invented), and
 *     pack -> unpack gives the same signals back (a fixed point after one round);
 *   - LEG_STATE through the node's codec: a payload it accepts has every value inside the
 *     DBC ranges, and packing the decoded state gives the same frame bits back;
 *   - the scaling: lengths always pack into the DBC's +-4000 (0.1 mm), speeds into 0..20000,
 *     monotonic, and raw -> Q16 -> raw is the identity over the whole DBC range.
 */
#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_input.h"
#include "walknet/node.h"
#include "walknet_dbc.h"

#define WN_FUZZ_MSG(name, NAME)                                                            \
    static void fuzz_##name(const uint8_t *d, size_t n)                                    \
    {                                                                                      \
        struct walknet_dbc_##name##_t m, m2;                                               \
        uint8_t buf[8], buf2[8];                                                           \
        const size_t len = WALKNET_DBC_##NAME##_LENGTH;                                    \
        size_t i;                                                                          \
        int rc;                                                                            \
        memset(&m, 0, sizeof m);                                                           \
        memset(&m2, 0, sizeof m2);                                                         \
        rc = walknet_dbc_##name##_unpack(&m, d, n);                                        \
        if (n < len) {                                                                     \
            FUZZ_CHECK(rc == -EINVAL);                                                     \
            return;                                                                        \
        }                                                                                  \
        FUZZ_CHECK(rc == 0);                                                               \
        FUZZ_CHECK(walknet_dbc_##name##_pack(buf, &m, len - 1u) == -EINVAL);              \
        FUZZ_CHECK(walknet_dbc_##name##_pack(buf, &m, sizeof buf) == (int)len);           \
        for (i = 0; i < len; i++) {                                                        \
            FUZZ_CHECK((buf[i] & (uint8_t)~d[i]) == 0u);                                   \
        }                                                                                  \
        FUZZ_CHECK(walknet_dbc_##name##_unpack(&m2, buf, len) == 0);                       \
        FUZZ_CHECK(memcmp(&m, &m2, sizeof m) == 0);                                        \
        FUZZ_CHECK(walknet_dbc_##name##_pack(buf2, &m2, len) == (int)len);                \
        FUZZ_CHECK(memcmp(buf, buf2, len) == 0);                                           \
    }
#include "fuzz_codec_msgs.h"
#undef WN_FUZZ_MSG

static void (*const messages[])(const uint8_t *, size_t) = {
#define WN_FUZZ_MSG(name, NAME) fuzz_##name,
#include "fuzz_codec_msgs.h"
#undef WN_FUZZ_MSG
};
#define MESSAGES (sizeof messages / sizeof messages[0])

static void fuzz_leg_state(const uint8_t d[8])
{
    wn_leg_state_t s, s2;
    uint8_t alive = 0xFF, alive2 = 0xFF, p[8];
    unsigned i;
    const wn_q16_t lmax = wn_can_raw_to_length(4000);
    memset(&s, 0x5A, sizeof s);
    if (wn_can_unpack_leg_state(d, &s, &alive) != 0) {
        return;
    }
    FUZZ_CHECK(s.swing <= 1u && s.ground_contact <= 1u && alive <= 15u);
    FUZZ_CHECK(s.foot_x >= -lmax && s.foot_x <= lmax);
    FUZZ_CHECK(s.foot_z >= -lmax && s.foot_z <= lmax);
    FUZZ_CHECK(s.pep_x >= -lmax && s.pep_x <= lmax);
    wn_can_pack_leg_state(p, &s, alive);
    for (i = 0; i < 8u; i++) {
        FUZZ_CHECK((p[i] & (uint8_t)~d[i]) == 0u);
    }
    FUZZ_CHECK(wn_can_unpack_leg_state(p, &s2, &alive2) == 0);
    FUZZ_CHECK(alive2 == alive && s2.swing == s.swing && s2.ground_contact == s.ground_contact);
    FUZZ_CHECK(s2.foot_x == s.foot_x && s2.foot_z == s.foot_z && s2.pep_x == s.pep_x);
    FUZZ_CHECK(s2.ms_since_touchdown == s.ms_since_touchdown);
}

static void fuzz_scaling(fuzz_in_t *in)
{
    const wn_q16_t x = (wn_q16_t)fuzz_u32(in);
    const int32_t lraw = wn_can_length_to_raw(x), sraw = wn_can_speed_to_raw(x);
    const int32_t r = (int32_t)(fuzz_u16(in) % 8001u) - 4000;
    const int32_t rs = (int32_t)(fuzz_u16(in) % 20001u);
    FUZZ_CHECK(lraw >= -4000 && lraw <= 4000);
    FUZZ_CHECK(sraw >= 0 && sraw <= 20000);
    if (x < INT32_MAX) {
        FUZZ_CHECK(wn_can_length_to_raw(x + 1) >= lraw && wn_can_speed_to_raw(x + 1) >= sraw);
    }
    FUZZ_CHECK(wn_can_length_to_raw(wn_can_raw_to_length(r)) == r);
    FUZZ_CHECK(wn_can_speed_to_raw(wn_can_raw_to_speed(rs)) == rs);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    if (size == 0u) {
        return 0;
    }
    messages[data[0] % MESSAGES](data + 1, size - 1u);
    if (size >= 9u) {
        fuzz_leg_state(data + 1);
    }
    fuzz_scaling(&in);
    return 0;
}
