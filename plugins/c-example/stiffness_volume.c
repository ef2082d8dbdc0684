/*
 * A handopt metric plugin in plain C: c_stiffness_volume, the object
 * stiffness of the compliant grasp, the same metric as the Rust example
 * (plugins/stiffness-volume), so the two can be compared.
 *
 * K_o = Ĝ K Ĝᵀ (6 x 6), Ĝ the grasp matrix with its torque rows divided by
 * the torque scale ρ (every entry in N/m); the value is det(K_o)^(1/6), the
 * geometric mean of its eigenvalues, in N/m. Configuration (JSON): {} or
 * {"log10": true}.
 *
 * Build (README beside this file):
 *   cc -shared -fPIC -O2 -I engine/plugin/include -o libc_stiffness_volume.so \
 *      plugins/c-example/stiffness_volume.c -lm
 */
#include "handopt_plugin.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int log10;
} Metric;

/* Element (i, j) of a host view. */
static double at(const HandoptMatView *m, size_t i, size_t j) {
    return m->data[i * m->row_stride + j * m->col_stride];
}

/* Write a message into the host's buffer (at most cap bytes). */
static HandoptStatus fail(HandoptErrorBuf *err, const char *msg) {
    size_t n = strlen(msg);
    if (n > err->cap) n = err->cap;
    memcpy(err->data, msg, n);
    err->len = n;
    return HANDOPT_STATUS_ERROR;
}

/* The configuration without blanks equals `want`. */
static int config_is(const uint8_t *c, size_t len, const char *want) {
    size_t k = 0;
    for (size_t i = 0; i < len; i++) {
        if (c[i] == ' ' || c[i] == '\n' || c[i] == '\t' || c[i] == '\r') continue;
        if (want[k] == '\0' || want[k] != (char)c[i]) return 0;
        k++;
    }
    return want[k] == '\0';
}

static HandoptStatus create(const uint8_t *config, size_t len, void **out, HandoptErrorBuf *err) {
    int log10v;
    if (len == 0 || config_is(config, len, "{}") || config_is(config, len, "{\"log10\":false}")) {
        log10v = 0;
    } else if (config_is(config, len, "{\"log10\":true}")) {
        log10v = 1;
    } else {
        return fail(err, "unknown configuration; expected {} or {\"log10\": true}");
    }
    Metric *m = malloc(sizeof *m);
    if (m == NULL) return fail(err, "out of memory");
    m->log10 = log10v;
    *out = m;
    return HANDOPT_STATUS_OK;
}

/* det of an n x n matrix (row-major, overwritten) by Gaussian elimination
 * with partial pivoting. */
static double det(double *a, size_t n) {
    double d = 1.0;
    for (size_t c = 0; c < n; c++) {
        size_t p = c;
        for (size_t i = c + 1; i < n; i++)
            if (fabs(a[i * n + c]) > fabs(a[p * n + c])) p = i;
        if (a[p * n + c] == 0.0) return 0.0;
        if (p != c) {
            for (size_t j = 0; j < n; j++) {
                double t = a[p * n + j];
                a[p * n + j] = a[c * n + j];
                a[c * n + j] = t;
            }
            d = -d;
        }
        d *= a[c * n + c];
        for (size_t i = c + 1; i < n; i++) {
            double f = a[i * n + c] / a[c * n + c];
            for (size_t j = c; j < n; j++) a[i * n + j] -= f * a[c * n + j];
        }
    }
    return d;
}

static HandoptStatus evaluate(void *handle, const HandoptGraspView *g, double *value,
                              HandoptErrorBuf *err) {
    const Metric *m = handle;
    size_t n = 3 * g->n_contacts;
    if (g->k.nrows != n || g->k.ncols != n || g->g.nrows != 6 || g->g.ncols != n)
        return fail(err, "the grasp has no compliant stiffness (a singular grasp): nothing to measure");
    if (!(g->torque_scale > 0.0)) return fail(err, "the grasp has no torque scale");
    /* GK = Ĝ K (6 x n), then K_o = GK Ĝᵀ (6 x 6). */
    double *gk = calloc(6 * n, sizeof(double));
    if (gk == NULL) return fail(err, "out of memory");
    double ko[36];
    for (size_t r = 0; r < 6; r++) {
        double s = r < 3 ? 1.0 : 1.0 / g->torque_scale;
        for (size_t c = 0; c < n; c++) {
            double x = 0.0;
            for (size_t k = 0; k < n; k++) x += at(&g->g, r, k) * at(&g->k, k, c);
            gk[r * n + c] = s * x;
        }
    }
    for (size_t r = 0; r < 6; r++)
        for (size_t c = 0; c < 6; c++) {
            double s = c < 3 ? 1.0 : 1.0 / g->torque_scale;
            double x = 0.0;
            for (size_t k = 0; k < n; k++) x += gk[r * n + k] * at(&g->g, c, k);
            ko[r * 6 + c] = s * x;
        }
    free(gk);
    double d = det(ko, 6);
    if (!(d > 0.0)) return fail(err, "G K Gᵀ is not positive definite: the grasp has no stiffness in some direction");
    double v = pow(d, 1.0 / 6.0);
    *value = m->log10 ? log10(v) : v;
    return HANDOPT_STATUS_OK;
}

static void destroy(void *handle) { free(handle); }

static const HandoptMetricEntry METRICS[] = {
    {"c_stiffness_volume",
     "object stiffness of the compliant grasp: det(G K Gᵀ)^(1/6) with torque rows over ρ, N/m (C plugin example)",
     1, create, evaluate, destroy},
};

static const HandoptDescriptor DESCRIPTOR = {
    HANDOPT_ABI_VERSION, sizeof(HandoptDescriptor), HANDOPT_SDK_VERSION, "c-example",
    sizeof METRICS / sizeof METRICS[0], METRICS,
};

HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1(void) { return &DESCRIPTOR; }
