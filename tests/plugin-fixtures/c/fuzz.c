/* A C plugin whose descriptor is read from the environment, for the
 * descriptor fuzz test (tests/tests/commands/fuzz.rs, `plugin_descriptors`):
 * HANDOPT_FUZZ holds fields separated by ';':
 *   abi=N size=N sdk=S name=S n=N metrics=0|1 then per metric
 *   id=S desc=S ts=N create=ok|nullhandle|error|overlong|null
 *   evaluate=ok|nan|inf|error|status42|overlong|panic|null destroy=ok|null
 * A string field is NULL for "NULL", the empty string for "", a control
 * string for "CTRL", invalid UTF-8 for "BAD", else as given. The host must
 * answer every combination with a message or a value, never a crash. */
#include "handopt_plugin.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX 8

static int NO_STATE;
static char STRINGS[64][128];
static int N_STRINGS;
static HandoptMetricEntry ENTRIES[MAX];
static HandoptDescriptor DESC;

static const char *text(const char *v) {
    if (strcmp(v, "NULL") == 0) return NULL;
    if (strcmp(v, "CTRL") == 0) return "\x1b[31mred\x1b[0m\nline";
    if (strcmp(v, "BAD") == 0) return "\xff\xfe\xc3";
    if (N_STRINGS >= 64) return "x";
    strncpy(STRINGS[N_STRINGS], v, 127);
    return STRINGS[N_STRINGS++];
}

static HandoptStatus c_ok(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)e;
    *out = &NO_STATE;
    return HANDOPT_STATUS_OK;
}
static HandoptStatus c_nullhandle(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)e;
    *out = NULL;
    return HANDOPT_STATUS_OK;
}
static HandoptStatus say(HandoptErrorBuf *e, const char *msg, int overlong) {
    size_t n = strlen(msg) < e->cap ? strlen(msg) : e->cap;
    memcpy(e->data, msg, n);
    e->len = overlong ? 10 * e->cap + 3 : n;
    return HANDOPT_STATUS_ERROR;
}
static HandoptStatus c_error(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)out;
    return say(e, "\x1b[1mno\x1b[0m config\n", 0);
}
static HandoptStatus c_overlong(const uint8_t *c, size_t n, void **out, HandoptErrorBuf *e) {
    (void)c; (void)n; (void)out;
    return say(e, "long", 1);
}
static void d_ok(void *h) { (void)h; }

static HandoptStatus e_ok(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)e;
    *v = (double)g->n_contacts;
    return HANDOPT_STATUS_OK;
}
static HandoptStatus e_nan(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)e;
    *v = NAN;
    return HANDOPT_STATUS_OK;
}
static HandoptStatus e_inf(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)e;
    *v = INFINITY;
    return HANDOPT_STATUS_OK;
}
static HandoptStatus e_error(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    return say(e, "\x07" "bell", 0);
}
static HandoptStatus e_42(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v; (void)e;
    return (HandoptStatus)42;
}
static HandoptStatus e_overlong(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    return say(e, "long", 1);
}
static HandoptStatus e_panic(void *h, const HandoptGraspView *g, double *v, HandoptErrorBuf *e) {
    (void)h; (void)g; (void)v;
    say(e, "caught a panic", 0);
    return HANDOPT_STATUS_PANIC;
}

static void field(const char *key, const char *v, int m) {
    HandoptMetricEntry *x = m >= 0 ? &ENTRIES[m] : NULL;
    if (strcmp(key, "abi") == 0) DESC.abi_version = (uint32_t)strtoul(v, NULL, 10);
    else if (strcmp(key, "size") == 0) DESC.size = (size_t)strtoull(v, NULL, 10);
    else if (strcmp(key, "sdk") == 0) DESC.sdk_version = text(v);
    else if (strcmp(key, "name") == 0) DESC.name = text(v);
    else if (strcmp(key, "n") == 0) DESC.n_metrics = (size_t)strtoull(v, NULL, 10);
    else if (strcmp(key, "metrics") == 0) DESC.metrics = atoi(v) ? ENTRIES : NULL;
    else if (!x) return;
    else if (strcmp(key, "id") == 0) x->id = text(v);
    else if (strcmp(key, "desc") == 0) x->description = text(v);
    else if (strcmp(key, "ts") == 0) x->thread_safe = (uint8_t)atoi(v);
    else if (strcmp(key, "create") == 0)
        x->create = strcmp(v, "ok") == 0 ? c_ok : strcmp(v, "nullhandle") == 0 ? c_nullhandle
                  : strcmp(v, "error") == 0 ? c_error : strcmp(v, "overlong") == 0 ? c_overlong : NULL;
    else if (strcmp(key, "evaluate") == 0)
        x->evaluate = strcmp(v, "ok") == 0 ? e_ok : strcmp(v, "nan") == 0 ? e_nan : strcmp(v, "inf") == 0 ? e_inf
                    : strcmp(v, "error") == 0 ? e_error : strcmp(v, "status42") == 0 ? e_42
                    : strcmp(v, "overlong") == 0 ? e_overlong : strcmp(v, "panic") == 0 ? e_panic : NULL;
    else if (strcmp(key, "destroy") == 0) x->destroy = strcmp(v, "ok") == 0 ? d_ok : NULL;
}

HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1(void) {
    static int read;
    if (read) return &DESC;
    read = 1;
    DESC.abi_version = HANDOPT_ABI_VERSION;
    DESC.size = sizeof(HandoptDescriptor);
    DESC.sdk_version = HANDOPT_SDK_VERSION;
    DESC.name = "fuzz";
    const char *spec = getenv("HANDOPT_FUZZ");
    static char buf[4096];
    strncpy(buf, spec ? spec : "", sizeof buf - 1);
    int m = -1;
    for (char *tok = strtok(buf, ";"); tok; tok = strtok(NULL, ";")) {
        char *eq = strchr(tok, '=');
        if (!eq) continue;
        *eq = 0;
        if (strcmp(tok, "id") == 0 && m + 1 < MAX) m++;
        field(tok, eq + 1, m);
    }
    return &DESC;
}
