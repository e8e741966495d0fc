/*
 * port/qemu/main_lib.c - the "agent library" image: all of firmware/core linked in
 * whole (no section garbage collection), so that tools/check_nofloat.sh sees every
 * function of the core, reachable or not, together with whatever library helpers
 * (libgcc, libc) they pull in. main() runs one step so the image is also runnable.
 */
#include "walknet/agent.h"

int main(void)
{
    wn_config_t cfg;
    wn_agent_t agent;
    wn_sensors_t s = {{0, 0, 0}, 1u};
    const wn_body_command_t cmd = {1u, 0};
    wn_neighbour_table_t nb;
    wn_agent_output_t out;
    int i;
    for (i = 0; i < WN_LEG_COUNT; ++i) {
        nb.leg[i].valid = 0u;
        nb.leg[i].age_ms = 0u;
    }
    wn_config_default(&cfg, WN_LEG_L1);
    for (i = 0; i < WN_JOINTS; ++i) {
        s.joint_angle[i] = cfg.geometry.q_rest[i];
    }
    wn_agent_init(&agent, &cfg);
    wn_agent_step(&agent, 0u, &s, &cmd, &nb, &out);
    return 0;
}
