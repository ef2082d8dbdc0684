/*
 * handopt_plugin.h — the handopt metric plugin ABI, version 1, for C and C++.
 *
 * The same types as engine/plugin/src/abi.rs (the Rust side); a test
 * (tests/tests/plugins.rs) compiles a C program that prints the size and
 * every field offset of each struct below and compares them with the Rust
 * layout, so this header cannot drift from it.
 *
 * A plugin library exports one symbol, handopt_plugin_v1 (the ABI major
 * version is in the name): a function returning a pointer to a static
 * HandoptDescriptor. Fields are only ever appended; `size` says how many the
 * side that filled the struct knows. Matrices cross as host-owned strided
 * views, valid only during the call: never keep a pointer. Every plugin
 * function returns a HandoptStatus and, on failure, writes a UTF-8 message
 * of at most `cap` bytes into the host's HandoptErrorBuf (setting `len`).
 * No function may unwind into the host: a C++ plugin catches every exception
 * in each entry point.
 */
#ifndef HANDOPT_PLUGIN_H
#define HANDOPT_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ABI major version; part of the entry symbol's name. */
#define HANDOPT_ABI_VERSION 1u
/* The entry symbol's name. */
#define HANDOPT_ENTRY_SYMBOL "handopt_plugin_v1"

/* Outcome of a plugin call. */
typedef int32_t HandoptStatus;
/* Success. */
#define HANDOPT_STATUS_OK 0
/* The metric reported an error (message in the buffer). */
#define HANDOPT_STATUS_ERROR 1
/* The metric panicked / threw (message in the buffer); caught by the plugin. */
#define HANDOPT_STATUS_PANIC 2

/*
 * A read-only, strided view of a double matrix owned by the host, valid only
 * during one call: element (i, j) is data[i * row_stride + j * col_stride].
 * `data` may dangle when the view is empty (0 rows or columns).
 */
typedef struct HandoptMatView {
    const double *data;
    size_t nrows;
    size_t ncols;
    size_t row_stride; /* step between rows, in elements */
    size_t col_stride; /* step between columns, in elements */
} HandoptMatView;

/*
 * One grasp, as a plugin sees it. Lengths in the grasp's length unit, forces
 * in N. Views the host could not compute (a singular grasp has no K or E)
 * are empty (0 rows). Host-owned, valid only during the call.
 */
typedef struct HandoptGraspView {
    size_t size;          /* sizeof(HandoptGraspView) of the host */
    size_t n_contacts;    /* nc */
    HandoptMatView g;     /* grasp matrix G (6 x 3nc) */
    HandoptMatView j;     /* hand Jacobian J (3nc x nq) */
    HandoptMatView k;     /* contact-point stiffness K of the compliant model (3nc x 3nc) */
    HandoptMatView e;     /* controllable internal forces E (3nc x h) */
    HandoptMatView s;     /* active input map S (nq x na) */
    HandoptMatView kz;    /* actuation stiffness Kz (na x na) */
    HandoptMatView normals; /* inward contact normals (nc x 3) */
    HandoptMatView points;  /* contact points (nc x 3) */
    double object_center[3]; /* torque reference */
    double torque_scale;     /* rho, the object's largest radius */
    double mu;               /* friction coefficient */
    double fmin;             /* minimum normal force (N) */
    double fmax;             /* maximum force magnitude (N) */
    double w[6];             /* external wrench [N; N m] */
} HandoptGraspView;

/* Where a plugin writes an error message: host-owned bytes, capacity `cap`;
 * the plugin writes at most `cap` bytes and sets `len` (the host also clamps
 * `len` to `cap`). */
typedef struct HandoptErrorBuf {
    uint8_t *data;
    size_t cap;
    size_t len;
} HandoptErrorBuf;

/* Create a metric instance from a JSON configuration (UTF-8 bytes, not
 * NUL-terminated; "{}" when none is given); store it in *out. */
typedef HandoptStatus (*HandoptCreateFn)(const uint8_t *config, size_t len, void **out,
                                         HandoptErrorBuf *err);
/* Evaluate an instance on a grasp; store the value in *value. A value that
 * is not finite is refused by the host. */
typedef HandoptStatus (*HandoptEvaluateFn)(void *handle, const HandoptGraspView *grasp,
                                           double *value, HandoptErrorBuf *err);
/* Free an instance. */
typedef void (*HandoptDestroyFn)(void *handle);

/* One metric of a plugin. */
typedef struct HandoptMetricEntry {
    const char *id;          /* metric id (NUL-terminated, static; letters, digits, _ - ., 1 to 100) */
    const char *description; /* one line (NUL-terminated, static) */
    uint8_t thread_safe;     /* 1 when an instance may be evaluated from several threads at once */
    HandoptCreateFn create;
    HandoptEvaluateFn evaluate;
    HandoptDestroyFn destroy;
} HandoptMetricEntry;

/* What the entry symbol returns (static, lives as long as the library). */
typedef struct HandoptDescriptor {
    uint32_t abi_version;  /* HANDOPT_ABI_VERSION the library was built for */
    size_t size;           /* sizeof(HandoptDescriptor) of the library */
    const char *sdk_version; /* the SDK / header version (NUL-terminated) */
    const char *name;      /* plugin name (NUL-terminated) */
    size_t n_metrics;      /* at most 1024 */
    const HandoptMetricEntry *metrics;
} HandoptDescriptor;

/* The entry function: define it in the plugin as
 *   HANDOPT_EXPORT const HandoptDescriptor *handopt_plugin_v1(void) { ... } */
typedef const HandoptDescriptor *(*HandoptEntryFn)(void);

#if defined(_WIN32)
#define HANDOPT_EXPORT __declspec(dllexport)
#else
#define HANDOPT_EXPORT __attribute__((visibility("default")))
#endif

/* The header's version: the handopt SDK version it matches. */
#define HANDOPT_SDK_VERSION "0.1.0"

#ifdef __cplusplus
}
#endif

#endif /* HANDOPT_PLUGIN_H */
