/*
 * test-c: a plugin written against tines_plugin.h alone, for the host's tests.
 *
 *   cc -std=c11 -Wall -Wextra -shared -fPIC -I core/abi/include \
 *      tests/plugins/c/test_plugin.c -o libtest_c.so
 *
 * Node types:
 *   CPing    (action)    in id: string = "c"; out count: int (optional).
 *                        Counts its ticks, writes the count, logs "cping <count>" at INFO.
 *   CCompare (condition) in value: float (required); in threshold: float = 0.5.
 *                        SUCCESS if value > threshold.
 *
 * Switches for the host's error tests (each still builds a loadable library):
 *   -DTINES_TEST_WRONG_ABI   the descriptor claims ABI version 99;
 *   -DTINES_TEST_ABI_V1      the descriptor claims ABI version 1 (a plugin of SDK v1);
 *   -DTINES_TEST_REFUSE_INIT the plugin's init hook refuses to start;
 *   -DTINES_TEST_HOOK_LOG='"path"'  init and shutdown append "init" / "shutdown" to path;
 *   -DTINES_TEST_NO_ENTRY    the entry symbol is missing (another function is exported);
 *   -DTINES_TEST_DUPLICATE   CPing is called Ping, colliding with the Rust test plugin.
 */
#include <stdio.h>
#include <stdlib.h>

#include "tines_plugin.h"

/* A tines_str from a string literal, usable in static initializers. */
#define LIT(s) { (s), sizeof(s) - 1 }

#ifdef TINES_TEST_WRONG_ABI
#define TEST_ABI_VERSION 99u
#elif defined(TINES_TEST_ABI_V1)
#define TEST_ABI_VERSION 1u
#else
#define TEST_ABI_VERSION TINES_ABI_VERSION
#endif

#ifdef TINES_TEST_DUPLICATE
#define CPING_NAME "Ping"
#else
#define CPING_NAME "CPing"
#endif

static const tines_str TARGET = LIT("tines_test_c");

/* Reads a number input, accepting an int where a float is wanted. */
static bool input_number(const tines_host_api *host, tines_ctx *ctx, uint32_t port, double *out) {
    tines_value v;
    if (!host->get_input(ctx, port, &v)) return false;
    switch (v.type) {
    case TINES_TYPE_FLOAT: *out = v.as.f; return true;
    case TINES_TYPE_INT: *out = (double)v.as.i; return true;
    default: return false;
    }
}

static void fail(const tines_host_api *host, tines_ctx *ctx, const char *reason) {
    host->set_failure(ctx, tines_str_from(reason));
}

/* ---- CPing ------------------------------------------------------------------------ */

enum { CPING_ID = 0, CPING_COUNT = 1 };

typedef struct cping {
    const tines_host_api *host; /* create is the only call that is given it: keep it */
    int64_t count;
} cping;

static const tines_value cping_id_default = { .type = TINES_TYPE_STRING, .as.s = LIT("c") };

static const tines_port_spec cping_ports[] = {
    [CPING_ID] = { .name = LIT("id"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &cping_id_default,
                   .optional = false, .doc = LIT("a label, shown in the log event's fields") },
    [CPING_COUNT] = { .name = LIT("count"), .type = TINES_TYPE_INT, .dir = TINES_DIR_OUT, .default_value = NULL,
                      .optional = true, .doc = LIT("ticks so far") },
};

static void *cping_create(const tines_host_api *host, tines_init *init) {
    cping *self = malloc(sizeof *self);
    if (!self) {
        host->init_error(init, tines_str_from("out of memory"));
        return NULL;
    }
    self->host = host;
    self->count = 0;
    return self;
}

static tines_status cping_tick(void *p, tines_ctx *ctx) {
    cping *self = p;
    const tines_host_api *host = self->host;
    self->count++;

    tines_value out = { .type = TINES_TYPE_INT, .as.i = self->count };
    tines_str error = { NULL, 0 };
    if (!host->set_output(ctx, CPING_COUNT, &out, &error)) {
        host->set_failure(ctx, error); /* error is host memory, valid until the next host call */
        return TINES_FAILURE;
    }

    /* The id's view is only valid during this tick: copy what we keep, here nothing. */
    tines_value id;
    tines_str id_s = { NULL, 0 };
    if (host->get_input(ctx, CPING_ID, &id) && id.type == TINES_TYPE_STRING) id_s = id.as.s;

    char message[48], fields[160];
    int n = snprintf(message, sizeof message, "cping %lld", (long long)self->count);
    int f = snprintf(fields, sizeof fields, "count=%lld id=%.*s", (long long)self->count, (int)(id_s.len > 64 ? 64 : id_s.len),
                     id_s.ptr ? id_s.ptr : "");
    tines_str msg = { message, n > 0 ? (size_t)n : 0 };
    tines_str fld = { fields, f > 0 ? (size_t)f : 0 };
    host->log(TINES_LEVEL_INFO, TARGET, msg, fld);
    /* The same as a typed event: the run record keeps `count` an int, `id` a string. */
    tines_field event_fields[2] = {
        { .key = tines_str_from("count"), .value = { .type = TINES_TYPE_INT, .as.i = self->count } },
        { .key = tines_str_from("id"), .value = { .type = TINES_TYPE_STRING, .as.s = id_s } },
    };
    host->event(TINES_LEVEL_INFO, TARGET, tines_str_from("cping"), event_fields, 2);
    return TINES_SUCCESS;
}

/* ---- CCompare --------------------------------------------------------------------- */

enum { CCOMPARE_VALUE = 0, CCOMPARE_THRESHOLD = 1 };

typedef struct ccompare {
    const tines_host_api *host;
} ccompare;

static const tines_value ccompare_threshold_default = { .type = TINES_TYPE_FLOAT, .as.f = 0.5 };

static const tines_port_spec ccompare_ports[] = {
    [CCOMPARE_VALUE] = { .name = LIT("value"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_IN, .default_value = NULL,
                         .optional = false, .doc = LIT("the value compared") },
    [CCOMPARE_THRESHOLD] = { .name = LIT("threshold"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_IN,
                             .default_value = &ccompare_threshold_default, .optional = false,
                             .doc = LIT("SUCCESS when value is above it") },
};

static void *ccompare_create(const tines_host_api *host, tines_init *init) {
    ccompare *self = malloc(sizeof *self);
    if (!self) {
        host->init_error(init, tines_str_from("out of memory"));
        return NULL;
    }
    self->host = host;
    return self;
}

static tines_status ccompare_tick(void *p, tines_ctx *ctx) {
    ccompare *self = p;
    double value, threshold;
    if (!input_number(self->host, ctx, CCOMPARE_VALUE, &value)) {
        fail(self->host, ctx, "input `value` holds no number");
        return TINES_FAILURE;
    }
    if (!input_number(self->host, ctx, CCOMPARE_THRESHOLD, &threshold)) {
        fail(self->host, ctx, "input `threshold` holds no number");
        return TINES_FAILURE;
    }
    return value > threshold ? TINES_SUCCESS : TINES_FAILURE;
}

/* ---- Shared ----------------------------------------------------------------------- */

/* Neither node returns RUNNING, so there is nothing to halt. */
static void no_halt(void *self, tines_ctx *ctx) {
    (void)self;
    (void)ctx;
}

static void destroy(void *self) { free(self); }

/* ---- The descriptor --------------------------------------------------------------- */

static const tines_node_type nodes[] = {
    { .name = LIT(CPING_NAME), .kind = TINES_KIND_ACTION, .doc = LIT("Counts its ticks, writes and logs the count."),
      .ports = cping_ports, .n_ports = sizeof cping_ports / sizeof cping_ports[0], .create = cping_create,
      .tick = cping_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("CCompare"), .kind = TINES_KIND_CONDITION, .doc = LIT("SUCCESS if value > threshold."),
      .ports = ccompare_ports, .n_ports = sizeof ccompare_ports / sizeof ccompare_ports[0], .create = ccompare_create,
      .tick = ccompare_tick, .halt = no_halt, .destroy = destroy },
};

#ifdef TINES_TEST_REFUSE_INIT
static bool refuse_init(const tines_host_api *host, tines_str *error) {
    (void)host;
    *error = tines_str_from("the calibration file is missing");
    return false;
}
#endif

#ifdef TINES_TEST_HOOK_LOG
static void hook_log(const char *line) {
    FILE *f = fopen(TINES_TEST_HOOK_LOG, "a");
    if (f) {
        fprintf(f, "%s\n", line);
        fclose(f);
    }
}
static bool log_init(const tines_host_api *host, tines_str *error) {
    (void)error;
    hook_log(host && host->abi_version == TINES_ABI_VERSION ? "init" : "init without a host");
    return true;
}
static void log_shutdown(void) { hook_log("shutdown"); }
#endif

static const tines_plugin_descriptor descriptor = {
    TEST_ABI_VERSION,
    TINES_DESCRIPTOR_SIZES,
    .name = LIT("test-c"),
    .version = LIT("1.0.0"),
    .nodes = nodes,
    .n_nodes = sizeof nodes / sizeof nodes[0],
    .services = NULL,
    .n_services = 0,
#ifdef TINES_TEST_REFUSE_INIT
    .init = refuse_init,
#endif
#ifdef TINES_TEST_HOOK_LOG
    .init = log_init,
    .shutdown = log_shutdown,
#endif
};

#ifdef TINES_TEST_NO_ENTRY
/* Exported under another name, so the library loads but has no entry point. */
const tines_plugin_descriptor *tines_plugin_entry_missing(void);
const tines_plugin_descriptor *tines_plugin_entry_missing(void) { return &descriptor; }
#else
const tines_plugin_descriptor *tines_plugin_entry(void);
const tines_plugin_descriptor *tines_plugin_entry(void) { return &descriptor; }
#endif
