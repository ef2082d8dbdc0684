/* Prints the size and every field offset of the ABI's structs, one
 * "NAME VALUE" line each, for tests/tests/plugins.rs to compare with the
 * Rust layout (engine/plugin/src/abi.rs). */
#include "handopt_plugin.h"

#include <stdio.h>

#define SIZE(T) printf(#T " %zu\n", sizeof(T))
#define OFF(T, f) printf(#T "." #f " %zu\n", offsetof(T, f))

int main(void) {
    SIZE(HandoptMatView);
    OFF(HandoptMatView, data); OFF(HandoptMatView, nrows); OFF(HandoptMatView, ncols);
    OFF(HandoptMatView, row_stride); OFF(HandoptMatView, col_stride);
    SIZE(HandoptGraspView);
    OFF(HandoptGraspView, size); OFF(HandoptGraspView, n_contacts); OFF(HandoptGraspView, g);
    OFF(HandoptGraspView, j); OFF(HandoptGraspView, k); OFF(HandoptGraspView, e);
    OFF(HandoptGraspView, s); OFF(HandoptGraspView, kz); OFF(HandoptGraspView, normals);
    OFF(HandoptGraspView, points); OFF(HandoptGraspView, object_center);
    OFF(HandoptGraspView, torque_scale); OFF(HandoptGraspView, mu); OFF(HandoptGraspView, fmin);
    OFF(HandoptGraspView, fmax); OFF(HandoptGraspView, w);
    SIZE(HandoptErrorBuf);
    OFF(HandoptErrorBuf, data); OFF(HandoptErrorBuf, cap); OFF(HandoptErrorBuf, len);
    SIZE(HandoptMetricEntry);
    OFF(HandoptMetricEntry, id); OFF(HandoptMetricEntry, description);
    OFF(HandoptMetricEntry, thread_safe); OFF(HandoptMetricEntry, create);
    OFF(HandoptMetricEntry, evaluate); OFF(HandoptMetricEntry, destroy);
    SIZE(HandoptDescriptor);
    OFF(HandoptDescriptor, abi_version); OFF(HandoptDescriptor, size);
    OFF(HandoptDescriptor, sdk_version); OFF(HandoptDescriptor, name);
    OFF(HandoptDescriptor, n_metrics); OFF(HandoptDescriptor, metrics);
    printf("HANDOPT_ABI_VERSION %u\n", HANDOPT_ABI_VERSION);
    printf("HANDOPT_STATUS_OK %d\nHANDOPT_STATUS_ERROR %d\nHANDOPT_STATUS_PANIC %d\n",
           HANDOPT_STATUS_OK, HANDOPT_STATUS_ERROR, HANDOPT_STATUS_PANIC);
    printf("HANDOPT_ENTRY_SYMBOL %s\nHANDOPT_SDK_VERSION %s\n", HANDOPT_ENTRY_SYMBOL, HANDOPT_SDK_VERSION);
    return 0;
}
