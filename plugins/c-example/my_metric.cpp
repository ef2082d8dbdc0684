// The C++ variant of a handopt metric plugin (README.md beside this file):
// every entry point catches its exceptions; the entry symbol is extern "C".
// c++ -shared -fPIC -O2 -std=c++17 -I engine/plugin/include -o libmy_metric.so plugins/c-example/my_metric.cpp
#include "handopt_plugin.h"
#include <cstring>
#include <exception>
#include <string>

static HandoptStatus fail(HandoptErrorBuf *err, const std::string &msg) {
    size_t n = msg.size() < err->cap ? msg.size() : err->cap;
    std::memcpy(err->data, msg.data(), n);
    err->len = n;
    return HANDOPT_STATUS_ERROR;
}

struct MyMetric { double scale = 1.0; };

static HandoptStatus create(const uint8_t *, size_t, void **out, HandoptErrorBuf *err) {
    try { *out = new MyMetric(); return HANDOPT_STATUS_OK; }
    catch (const std::exception &e) { return fail(err, e.what()); }
}

static HandoptStatus evaluate(void *h, const HandoptGraspView *g, double *value, HandoptErrorBuf *err) {
    try {
        *value = static_cast<MyMetric *>(h)->scale * double(g->n_contacts);
        return HANDOPT_STATUS_OK;
    } catch (const std::exception &e) { return fail(err, e.what()); }
    catch (...) { return fail(err, "unknown exception"); }
}

static void destroy(void *h) { delete static_cast<MyMetric *>(h); }

static const HandoptMetricEntry METRICS[] = {
    {"my_metric", "what it measures, in which unit", 1, create, evaluate, destroy},
};
static const HandoptDescriptor DESCRIPTOR = {
    HANDOPT_ABI_VERSION, sizeof(HandoptDescriptor), HANDOPT_SDK_VERSION, "my-plugin", 1, METRICS,
};

extern "C" HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1() { return &DESCRIPTOR; }
