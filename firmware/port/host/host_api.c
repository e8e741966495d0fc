/*
 * host_api.c - layout facts of the host build for the cffi binding (see host_api.h).
 * Host only: the firmware images do not link this file.
 */
#include <string.h>
#include "walknet/node.h"
#include "host_api.h"

#define SIZE_OF(t) { #t, sizeof(t) }

static const struct {
    const char *name;
    size_t size;
} sizes[] = {
    SIZE_OF(wn_node_t),        SIZE_OF(wn_config_t),      SIZE_OF(wn_agent_t),
    SIZE_OF(wn_agent_output_t), SIZE_OF(wn_sensors_t),    SIZE_OF(wn_body_command_t),
    SIZE_OF(wn_leg_state_t),   SIZE_OF(wn_neighbour_table_t), SIZE_OF(wn_can_frame_t),
    SIZE_OF(wn_port_t),        SIZE_OF(wn_link_t),        SIZE_OF(wn_host_out_t),
};

size_t wn_host_sizeof(const char *type_name)
{
    size_t i;
    for (i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        if (strcmp(sizes[i].name, type_name) == 0) {
            return sizes[i].size;
        }
    }
    return 0;
}

size_t wn_host_node_offset(const char *field_name)
{
    if (strcmp(field_name, "nb") == 0) {
        return offsetof(wn_node_t, nb);
    }
    if (strcmp(field_name, "out") == 0) {
        return offsetof(wn_node_t, out);
    }
    if (strcmp(field_name, "tx") == 0) {
        return offsetof(wn_node_t, tx);
    }
    if (strcmp(field_name, "drops") == 0) {
        return offsetof(wn_node_t, drops);
    }
    return (size_t)-1;
}

void wn_host_speed_range(int32_t *min_q16, int32_t *max_q16)
{
    *min_q16 = WN_SPEED_MIN;
    *max_q16 = WN_SPEED_MAX;
}
