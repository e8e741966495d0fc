/*
 * test_config_check.c - wn_config_check (config.c): the defaults of every leg pass, and a
 * field pushed just past either end of its range is named, while its bound itself passes.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "walknet/config.h"

static void defaults_pass(void **state)
{
    int leg;
    wn_config_t cfg;
    (void)state;
    for (leg = 0; leg < WN_LEG_COUNT; leg++) {
        wn_config_default(&cfg, (wn_leg_id_t)leg);
        assert_null(wn_config_check(&cfg));
    }
}

static void assert_named(const wn_config_t *cfg, const char *name)
{
    const char *bad = wn_config_check(cfg);
    assert_non_null(bad);
    assert_string_equal(bad, name);
}

static void rule_signs(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, WN_LEG_R2);
    cfg.coordination.r1_ipsi = 0; /* no inhibition at all is still rule 1 */
    assert_null(wn_config_check(&cfg));
    cfg.coordination.r1_ipsi = 1; /* rule 1 may not move the PEP forward */
    assert_named(&cfg, "coordination.r1_ipsi");

    wn_config_default(&cfg, WN_LEG_R2);
    cfg.coordination.r2_contra = -1; /* rule 2 excites */
    assert_named(&cfg, "coordination.r2_contra");

    wn_config_default(&cfg, WN_LEG_R2);
    cfg.coordination.r3_ipsi_start = WN_Q16_INT(1); /* a fraction: 1 passes */
    assert_null(wn_config_check(&cfg));
    cfg.coordination.r3_ipsi_start = WN_Q16_INT(1) + 1;
    assert_named(&cfg, "coordination.r3_ipsi_start");
}

static void integers_and_relations(void **state)
{
    wn_config_t cfg;
    (void)state;
    wn_config_default(&cfg, WN_LEG_L1);
    cfg.mmc_iterations = 0;
    assert_named(&cfg, "mmc_iterations");

    wn_config_default(&cfg, WN_LEG_L1);
    cfg.stale_after_ms = (uint16_t)(2 * cfg.movement.control_period_ms - 1);
    assert_named(&cfg, "stale_after_ms");

    wn_config_default(&cfg, WN_LEG_L1);
    cfg.movement.pep_x = cfg.movement.aep_x; /* no power stroke left */
    assert_named(&cfg, "movement.pep_x");

    wn_config_default(&cfg, WN_LEG_L1);
    cfg.coordination.pep_min_x = cfg.movement.pep_x + 1;
    assert_named(&cfg, "coordination.pep_min_x");

    wn_config_default(&cfg, WN_LEG_L1);
    cfg.state_net = (wn_state_net_kind_t)3;
    assert_named(&cfg, "state_net");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(defaults_pass),
        cmocka_unit_test(rule_signs),
        cmocka_unit_test(integers_and_relations),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
