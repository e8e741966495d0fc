/*
 * port/qemu/sizeof_probe.c - compiled for Cortex-M3 but never linked: the size of this
 * constant, read with `nm -S` from the object, is sizeof(wn_agent_t) on the target
 * (agent_ram_bytes of the firmware bench), without running anything.
 */
#include "walknet/agent.h"

extern const char wn_probe_sizeof_agent[sizeof(wn_agent_t)];
const char wn_probe_sizeof_agent[sizeof(wn_agent_t)] = {0};
