/*
 * host_api.h - what the host library adds for the Python binding (host_sim/walknet_sim/
 * firmware.py): the sizes of the public structs as the compiler laid them out, so that
 * the binding can prove its cdefs (made from the real headers) match the library.
 */
#ifndef WALKNET_HOST_API_H
#define WALKNET_HOST_API_H

#include <stddef.h>

/* sizeof of a public type by name ("wn_node_t", "wn_config_t", ...); 0 if unknown. */
size_t wn_host_sizeof(const char *type_name);
/* offsetof the neighbour table and the agent output in wn_node_t (layout spot checks). */
size_t wn_host_node_offset(const char *field_name);

#endif
