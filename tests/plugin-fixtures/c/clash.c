/* C plugin fixture for `plugins check` (tests/tests/commands/plugins.rs):
 * metrics whose ids clash — with a built-in (pcr) and with each other — and
 * one that fails on every call. Each must fail the conformance checks, not
 * pass them and be refused later by `eval --plugin`. */
#include "handopt_plugin.h"

#include <string.h>

static int NO_STATE;

static HandoptStatus create(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)e;
    *out = &NO_STATE;
    return HANDOPT_STATUS_OK;
}
static void destroy(void *h) { (void)h; }

static HandoptStatus contacts(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)e;
    *v = (double)g->n_contacts;
    return HANDOPT_STATUS_OK;
}

static HandoptStatus always_fails(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    const char *msg = "not implemented";
    size_t n = strlen(msg) < e->cap ? strlen(msg) : e->cap;
    memcpy(e->data, msg, n);
    e->len = n;
    return HANDOPT_STATUS_ERROR;
}

static const HandoptMetricEntry METRICS[] = {
    {"pcr", "clashes with the built-in pcr (C fixture)", 1, create, contacts, destroy},
    {"c_twice", "defined twice (C fixture)", 1, create, contacts, destroy},
    {"c_twice", "defined twice (C fixture)", 1, create, contacts, destroy},
    {"c_always_fails", "fails on every call (C fixture)", 1, create, always_fails, destroy},
};

static const HandoptDescriptor DESCRIPTOR = {
    HANDOPT_ABI_VERSION, sizeof(HandoptDescriptor), HANDOPT_SDK_VERSION, "c-clash",
    sizeof METRICS / sizeof METRICS[0], METRICS,
};

HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1(void) { return &DESCRIPTOR; }
