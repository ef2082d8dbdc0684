/* C plugin fixtures for tests/tests/plugins.rs: one good metric and three
 * that misbehave as C code can: an error, an error whose reported length is
 * past the buffer's capacity, and a NaN. */
#include "handopt_plugin.h"

#include <string.h>

/* The metrics have no state; the host wants a non-null handle all the same. */
static int NO_STATE;

static HandoptStatus create(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)e;
    *out = &NO_STATE;
    return HANDOPT_STATUS_OK;
}

/* Returns OK and no instance: refused at load with the reason. */
static HandoptStatus create_null(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)e;
    *out = NULL;
    return HANDOPT_STATUS_OK;
}
static void destroy(void *h) { (void)h; }

static HandoptStatus contacts(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)e;
    *v = (double)g->n_contacts;
    return HANDOPT_STATUS_OK;
}

static HandoptStatus error(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    const char *msg = "no calibration table for this hand";
    size_t n = strlen(msg) < e->cap ? strlen(msg) : e->cap;
    memcpy(e->data, msg, n);
    e->len = n;
    return HANDOPT_STATUS_ERROR;
}

/* A message with terminal control codes and a newline. */
static HandoptStatus ansi(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    const char *msg = "\x1b[31mred\x1b[0m\nsecond line";
    size_t n = strlen(msg) < e->cap ? strlen(msg) : e->cap;
    memcpy(e->data, msg, n);
    e->len = n;
    return HANDOPT_STATUS_ERROR;
}

/* An unknown status and no message. */
static HandoptStatus silent(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v; (void)e;
    return (HandoptStatus)42;
}

/* Fills the whole buffer and claims ten times as much. */
static HandoptStatus overlong(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    memset(e->data, 'x', e->cap);
    e->len = 10 * e->cap + 7;
    return HANDOPT_STATUS_ERROR;
}

static HandoptStatus nan_value(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)e;
    *v = 0.0 / 0.0;
    return HANDOPT_STATUS_OK;
}

static const HandoptMetricEntry METRICS[] = {
    {"c_contacts", "number of contacts (C fixture)", 1, create, contacts, destroy},
    {"c_error", "always an error (C fixture)", 1, create, error, destroy},
    {"c_overlong_error", "an error whose length is past the buffer (C fixture)", 1, create, overlong, destroy},
    {"c_nan", "returns NaN (C fixture)", 1, create, nan_value, destroy},
    {"c_null_instance", "constructs nothing (C fixture)", 1, create_null, contacts, destroy},
    {"c_ansi", "an error with terminal control codes (C fixture)", 1, create, ansi, destroy},
    {"c_silent", "an unknown status, no message (C fixture)", 1, create, silent, destroy},
    {"c_null_evaluate", "no evaluate function (C fixture)", 1, create, NULL, destroy},
    {"c_null_create", "no constructor (C fixture)", 1, NULL, contacts, destroy},
    {"c_null_destroy", "no destructor (C fixture)", 1, create, contacts, NULL},
};

static const HandoptDescriptor DESCRIPTOR = {
    HANDOPT_ABI_VERSION, sizeof(HandoptDescriptor), HANDOPT_SDK_VERSION, "c-misbehaving",
    sizeof METRICS / sizeof METRICS[0], METRICS,
};

HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1(void) { return &DESCRIPTOR; }
