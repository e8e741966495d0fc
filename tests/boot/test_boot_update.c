/*
 * test_boot_update.c - whole updates through the bootloader on the file-backed flash model:
 * the application region equals the image afterwards and the config page and boot region
 * are byte for byte unchanged; a repeated block is written once; an image for other
 * hardware or another node is refused with zero flash operations; a session end abandons
 * the download; a power cut at any kind of point (invalidation, erase, in the middle of a
 * page write, between blocks, at the check) leaves an image that does not start, a
 * bootloader that answers after power-on, and a second update that succeeds.
 */
#include "boot_tester.h"

#define LEN 3000u
static uint8_t v1[LEN], v2[LEN];
static uint8_t boot_before[WN_BOOT_SIZE], config_before[WN_CONFIG_SIZE];

static rig_t *with_v1(void)
{
    rig_t *r;
    make_image(v1, LEN, T_HW, 0x010000u, 11u, (uint32_t)WN_IMAGE_STATE_VALID);
    make_image(v2, LEN, T_HW, 0x020100u, 22u, 0xFFFFFFFFu);
    r = rig_new(T_NODE, v1, LEN);
    memcpy(boot_before, flash_at(r, WN_BOOT_BASE), WN_BOOT_SIZE);
    memcpy(config_before, flash_at(r, WN_CONFIG_BASE), WN_CONFIG_SIZE);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP);
    return r;
}

static void identity_untouched(rig_t *r)
{
    assert_memory_equal(flash_at(r, WN_BOOT_BASE), boot_before, WN_BOOT_SIZE);
    assert_memory_equal(flash_at(r, WN_CONFIG_BASE), config_before, WN_CONFIG_SIZE);
}

/* The update as a tester runs it; 0 = all positive and the check said OK, else the step
 * (1..) that did not get its positive response. */
static int update_try(rig_t *r, const uint8_t *img, uint32_t len, uint16_t block)
{
    static const uint8_t exit_req[] = {0x37};
    uint8_t resp[64];
    uint32_t at = 0u;
    uint8_t ctr = 1u;
    programming(r);
    unlock(r);
    if (erase_for(r, r->b.node, img, resp) != 4 || resp[0] != 0x71) {
        return 1;
    }
    if (request_download(r, WN_APP_BASE, len, resp) != 4) {
        return 2;
    }
    while (at < len) {
        uint16_t n = (uint16_t)(len - at < block ? len - at : block);
        if (transfer(r, ctr, &img[at], n, resp) != 2 || resp[0] != 0x76) {
            return 3;
        }
        ctr++;
        at += n;
    }
    if (uds(r, exit_req, 1u, resp) != 1) {
        return 4;
    }
    if (check_routine(r, resp) != 5 || resp[4] != WN_IMAGE_OK) {
        return 5;
    }
    return 0;
}

/* Programming session, unlocked, erased for v2 and a download of LEN bytes open: where the
 * tests that send blocks by hand begin. */
static void open_download(rig_t *r, uint8_t *resp)
{
    programming(r);
    unlock(r);
    assert_int_equal(erase_for(r, T_NODE, v2, resp), 4);
    assert_int_equal(request_download(r, WN_APP_BASE, LEN, resp), 4);
}

static void power_on(rig_t *r)
{
    r->ff.dead = 0u;
    memset(&r->ram, 0, sizeof r->ram);
}

static void test_update_and_second_update(void **state)
{
    uint8_t v3[LEN + 1000u];
    rig_t *r = with_v1();
    (void)state;
    assert_int_equal(update(r, v2, LEN), WN_IMAGE_OK);
    /* what was written is the image, with state VALID */
    {
        const uint32_t valid = (uint32_t)WN_IMAGE_STATE_VALID;
        assert_memory_equal(flash_at(r, WN_APP_BASE), v2, T_STATE);
        assert_memory_equal(flash_at(r, WN_APP_BASE + T_STATE), &valid, 4);
        assert_memory_equal(flash_at(r, WN_APP_BASE + T_STATE + 4u), &v2[T_STATE + 4u], LEN - T_STATE - 4u);
    }
    /* 2 (invalidate v1) + 3 pages + one program call per block + 1 (VALID) */
    assert_int_equal(r->erases, 3u);
    assert_int_equal(r->programs, 1u + 3u + 1u);
    identity_untouched(r);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP);
    /* a longer image after it */
    make_image(v3, LEN + 1000u, T_HW, 0x030000u, 33u, 0xFFFFFFFFu);
    assert_int_equal(update(r, v3, LEN + 1000u), WN_IMAGE_OK);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP);
    identity_untouched(r);
    rig_free(r);
}

static void test_repeated_block_written_once(void **state)
{
    uint8_t resp[64];
    unsigned programs;
    rig_t *r = with_v1();
    (void)state;
    open_download(r, resp);
    assert_int_equal(transfer(r, 1u, v2, 1024u, resp), 2);
    programs = r->programs;
    /* the response was lost, the tester sends block 1 again */
    assert_int_equal(transfer(r, 1u, v2, 1024u, resp), 2);
    assert_memory_equal(resp, "\x76\x01", 2);
    assert_int_equal(r->programs, programs);
    assert_int_equal(transfer(r, 2u, &v2[1024], 1024u, resp), 2);
    assert_int_equal(transfer(r, 2u, &v2[1024], 1024u, resp), 2);
    /* skipping one: 0x73 */
    assert_int_equal(transfer(r, 4u, &v2[2048], LEN - 2048u, resp), 3);
    assert_int_equal(resp[2], 0x73);
    assert_int_equal(transfer(r, 3u, &v2[2048], LEN - 2048u, resp), 2);
    assert_int_equal(r->programs, programs + 2u);
    {
        static const uint8_t exit_req[] = {0x37};
        assert_int_equal(uds(r, exit_req, 1u, resp), 1);
    }
    assert_int_equal(check_routine(r, resp), 5);
    assert_int_equal(resp[4], WN_IMAGE_OK);
    rig_free(r);
}

static void test_counter_wraps(void **state)
{
    static uint8_t big[20000u];
    rig_t *r = with_v1();
    (void)state;
    make_image(big, (uint32_t)sizeof big, T_HW, 0x040000u, 44u, 0xFFFFFFFFu);
    /* 64-byte blocks: 313 blocks, the counter goes 0xFF -> 0x00 -> 0x01 ... */
    assert_int_equal(update_try(r, big, (uint32_t)sizeof big, 64u), 0);
    assert_memory_equal(flash_at(r, WN_APP_BASE), big, T_STATE);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP);
    rig_free(r);
}

static void test_refused_before_any_flash_operation(void **state)
{
    static uint8_t before[WN_FLASH_SIZE];
    uint8_t resp[64], other[LEN], bad[LEN];
    wn_image_header_t *h = (wn_image_header_t *)&bad[WN_IMAGE_HEADER_OFFSET];
    rig_t *r = with_v1();
    (void)state;
    memcpy(before, r->ff.mem, WN_FLASH_SIZE);
    programming(r);
    unlock(r);
    make_image(other, LEN, 0xF103u, 0x020000u, 5u, 0xFFFFFFFFu);
    assert_int_equal(erase_for(r, T_NODE, other, resp), 3); /* other hardware */
    assert_int_equal(resp[2], 0x31);
    assert_int_equal(erase_for(r, T_NODE + 1u, v2, resp), 3); /* another leg */
    assert_int_equal(resp[2], 0x31);
    memcpy(bad, v2, LEN);
    h->length = WN_APP_SIZE + 4u; /* does not fit */
    assert_int_equal(erase_for(r, T_NODE, bad, resp), 3);
    memcpy(bad, v2, LEN);
    h->length = 2998u; /* not a multiple of 4 */
    assert_int_equal(erase_for(r, T_NODE, bad, resp), 3);
    memcpy(bad, v2, LEN);
    h->magic = WN_IMAGE_MAGIC_BOOT; /* a bootloader image */
    assert_int_equal(erase_for(r, T_NODE, bad, resp), 3);
    assert_int_equal(resp[2], 0x31);
    assert_int_equal(ops(r), 0u);
    assert_memory_equal(r->ff.mem, before, WN_FLASH_SIZE);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP); /* v1 still starts */
    rig_free(r);
}

static void test_session_end_abandons_download(void **state)
{
    static const uint8_t def[] = {0x10, 0x01}, exit_req[] = {0x37};
    uint8_t resp[64];
    wn_can_frame_t f;
    int how;
    (void)state;
    for (how = 0; how < 2; ++how) {
        rig_t *r = with_v1();
        open_download(r, resp);
        assert_int_equal(transfer(r, 1u, v2, 1024u, resp), 2);
        if (how == 0) {
            assert_int_equal(uds(r, def, 2u, resp), 6);
        } else {
            r->now += WN_UDS_S3_MS + 1u; /* the tester went away */
            assert_int_equal(wn_boot_poll(&r->b, r->now, &f), 0);
            assert_int_equal(r->b.uds.session, WN_UDS_SESSION_DEFAULT);
        }
        programming(r);
        unlock(r);
        assert_int_equal(transfer(r, 2u, &v2[1024], 1024u, resp), 3);
        assert_int_equal(resp[2], 0x24);
        assert_int_equal(request_download(r, WN_APP_BASE, LEN, resp), 3);
        assert_int_equal(resp[2], 0x24);
        assert_int_equal(uds(r, exit_req, 1u, resp), 3);
        assert_int_equal(check_routine(r, resp), 3);
        assert_int_equal(rig_boot(r), WN_BOOT_STAY);
        identity_untouched(r);
        rig_free(r);
    }
}

static void test_wrong_content_never_valid(void **state)
{
    uint8_t bad[LEN];
    uint8_t resp[64];
    rig_t *r = with_v1();
    (void)state;
    /* one byte changed in transit: the CRC says so, the state stays unconfirmed */
    memcpy(bad, v2, LEN);
    bad[2000] ^= 0x40u;
    open_download(r, resp);
    assert_int_equal(transfer(r, 1u, bad, 1024u, resp), 2);
    assert_int_equal(transfer(r, 2u, &bad[1024], 1024u, resp), 2);
    assert_int_equal(transfer(r, 3u, &bad[2048], LEN - 2048u, resp), 2);
    {
        static const uint8_t exit_req[] = {0x37};
        assert_int_equal(uds(r, exit_req, 1u, resp), 1);
    }
    assert_int_equal(check_routine(r, resp), 5);
    assert_int_equal(resp[4], WN_IMAGE_BAD_CRC);
    assert_int_equal(rig_boot(r), WN_BOOT_STAY);
    /* another sealed image than announced at erase (same length, right CRC of its own) */
    make_image(bad, LEN, T_HW, 0x090000u, 99u, 0xFFFFFFFFu);
    open_download(r, resp);
    assert_int_equal(transfer(r, 1u, bad, 1024u, resp), 2);
    assert_int_equal(transfer(r, 2u, &bad[1024], 1024u, resp), 2);
    assert_int_equal(transfer(r, 3u, &bad[2048], LEN - 2048u, resp), 2);
    {
        static const uint8_t exit_req[] = {0x37};
        assert_int_equal(uds(r, exit_req, 1u, resp), 1);
    }
    assert_int_equal(check_routine(r, resp), 5);
    assert_int_equal(resp[4], WN_IMAGE_BAD_HEADER);
    assert_int_equal(rig_boot(r), WN_BOOT_STAY);
    rig_free(r);
}

static void test_flash_error_is_0x72(void **state)
{
    uint8_t resp[64];
    rig_t *r = with_v1();
    (void)state;
    open_download(r, resp);
    /* a half-word of block 2 is not erased (a bad cell): PGERR -> 0x72, the download is over */
    assert_int_equal(r->inner.program(r->inner.ctx, WN_APP_BASE + 1024u + 100u, (const uint8_t *)"\x12\x34", 2u),
                     WN_FLASH_OK);
    assert_int_equal(transfer(r, 1u, v2, 1024u, resp), 2);
    assert_int_equal(transfer(r, 2u, &v2[1024], 1024u, resp), 3);
    assert_memory_equal(resp, "\x7F\x36\x72", 3);
    assert_int_equal(transfer(r, 3u, &v2[2048], LEN - 2048u, resp), 3);
    assert_int_equal(resp[2], 0x24);
    assert_int_equal(rig_boot(r), WN_BOOT_STAY);
    /* erased again, it goes through */
    assert_int_equal(update_try(r, v2, LEN, 1024u), 0);
    rig_free(r);
}

/* Cut the power at the (k+1)-th flash operation of an update of v2 over v1. */
static void cut_at(uint32_t k)
{
    static const uint8_t rdbi[] = {0x22, 0xFD, 0x01};
    uint8_t resp[64];
    int step, decision;
    rig_t *r = with_v1();
    wn_flash_file_cut_after(&r->ff, (int32_t)k);
    step = update_try(r, v2, LEN, 1024u);
    assert_true(step != 0);     /* an update whose power went cannot succeed */
    assert_int_equal(r->ff.dead, 1);
    power_on(r);
    decision = rig_boot(r);
    identity_untouched(r);
    if (k == 0u) {
        /* the first half-word of the invalidation never happened: v1 as it was */
        assert_int_equal(decision, WN_BOOT_START_APP);
        assert_memory_equal(flash_at(r, WN_APP_BASE), v1, LEN);
    } else {
        assert_int_equal(decision, WN_BOOT_STAY);
        /* the bootloader answers, and says the image is not valid */
        assert_int_equal(uds(r, rdbi, 3u, resp), 8);
        assert_true(resp[7] != WN_IMAGE_OK);
    }
    assert_int_equal(update_try(r, v2, LEN, 1024u), 0);
    assert_int_equal(rig_boot(r), WN_BOOT_START_APP);
    identity_untouched(r);
    rig_free(r);
}

static void test_power_cut_everywhere(void **state)
{
    /* operations of this update: 2 invalidate, 3 erase, 1500 program, 2 state VALID */
    const uint32_t total = 2u + 3u + LEN / 2u + 2u;
    uint32_t k;
    (void)state;
    for (k = 0u; k < 12u; ++k) {
        cut_at(k); /* invalidation, each erase, the first half-words */
    }
    for (k = 12u; k < total - 4u; k += 97u) {
        cut_at(k); /* in the middle of page writes */
    }
    cut_at(5u + 512u);       /* the first half-word of block 2: between blocks */
    cut_at(total - 3u);      /* the last half-word of the image */
    cut_at(total - 2u);      /* the check: first half of VALID */
    cut_at(total - 1u);      /* the check: second half of VALID */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_update_and_second_update),   cmocka_unit_test(test_repeated_block_written_once),
        cmocka_unit_test(test_counter_wraps),              cmocka_unit_test(test_refused_before_any_flash_operation),
        cmocka_unit_test(test_session_end_abandons_download), cmocka_unit_test(test_wrong_content_never_valid),
        cmocka_unit_test(test_flash_error_is_0x72),        cmocka_unit_test(test_power_cut_everywhere),
    };
    return cmocka_run_group_tests(tests, 0, 0);
}
