/*
 * faulty: a plugin with one fault per compile-time switch, for the loader's tests. Built
 * with no switch it is a valid plugin ("faulty", node types Writer and Fine, service
 * FaultyRobot); each -DFAULT_... breaks one field of its descriptor the way a careless or
 * half-finished C plugin would.
 *
 *   cc -std=c11 -shared -fPIC -I core/abi/include -DFAULT_NULL_TICK \
 *      tests/plugins/c/faulty_plugin.c -o libfaulty.so
 *
 * Writer (action) misuses the host API at run time, as its `mode` input says:
 *   "input"  writes its input port `src`;        "range"  writes port #99;
 *   "read"   reads port #99 and its output port; "good"   writes `dst` = src;
 *   "utf8", "shape", "aligned", "loop" write a broken value (a string that is not UTF-8,
 *   a tensor whose shape does not hold its data, f32 data off its alignment, a list that
 *   holds itself); "skip" returns TINES_SKIPPED, which a leaf may not.
 * Garbage pointers (-DFAULT_GARBAGE_NODES, _NODE_NAME, _DEFAULT) point at addresses
 * nothing is mapped at; -DFAULT_HUGE_COUNT claims 2^40 node types. -DFAULT_CRASH_ON_LOAD
 * segfaults in a constructor (inside dlopen), -DFAULT_CRASH_IN_ENTRY aborts in
 * tines_plugin_entry.
 * It records whether the host accepted the call in `ok` and the host's message in
 * `error`, and always returns SUCCESS, so the test can look at what the host did.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tines_plugin.h"

#define LIT(s) { (s), sizeof(s) - 1 }

enum { W_SRC = 0, W_MODE = 1, W_DST = 2, W_OK = 3, W_ERROR = 4 };

static const tines_host_api *HOST;

static void *create(const tines_host_api *host, tines_init *init) {
    (void)init;
    HOST = host;
    return malloc(1);
}

static void destroy(void *self) { free(self); }
static void halt(void *self, tines_ctx *ctx) { (void)self; (void)ctx; }

static tines_status writer_tick(void *self, tines_ctx *ctx) {
    (void)self;
    tines_value mode;
    if (!HOST->get_input(ctx, W_MODE, &mode) || mode.type != TINES_TYPE_STRING) return TINES_FAILURE;
    tines_value v = { .type = TINES_TYPE_FLOAT, .as.f = 99.0 };
    tines_str error = { NULL, 0 };
    bool ok = true;
    if (mode.as.s.len == 5 && memcmp(mode.as.s.ptr, "input", 5) == 0) {
        ok = HOST->set_output(ctx, W_SRC, &v, &error);
    } else if (mode.as.s.len == 5 && memcmp(mode.as.s.ptr, "range", 5) == 0) {
        ok = HOST->set_output(ctx, 99, &v, &error);
    } else if (mode.as.s.len == 4 && memcmp(mode.as.s.ptr, "read", 4) == 0) {
        tines_value r;
        ok = HOST->get_input(ctx, 99, &r) || HOST->get_input(ctx, W_DST, &r);
        error = tines_str_from("read");
    } else if (mode.as.s.len == 4 && memcmp(mode.as.s.ptr, "utf8", 4) == 0) {
        static const char bad[] = { (char)0xff, (char)0xfe };
        tines_value b = { .type = TINES_TYPE_STRING, .as.s = { bad, 2 } };
        ok = HOST->set_output(ctx, W_DST, &b, &error);
    } else if (mode.as.s.len == 5 && memcmp(mode.as.s.ptr, "shape", 5) == 0) {
        static const size_t shape[] = { 2, 3 };
        static const uint8_t data[5] = { 0 };
        tines_value t = { .type = TINES_TYPE_TENSOR,
                          .as.tensor = { .dtype = TINES_DTYPE_U8, .shape = shape, .ndim = 2, .data = data, .len = 5 } };
        ok = HOST->set_output(ctx, W_DST, &t, &error);
    } else if (mode.as.s.len == 7 && memcmp(mode.as.s.ptr, "aligned", 7) == 0) {
        static const size_t shape[] = { 2 };
        static const float data[3] = { 0 };
        tines_value t = { .type = TINES_TYPE_TENSOR,
                          .as.tensor = { .dtype = TINES_DTYPE_F32, .shape = shape, .ndim = 1,
                                         .data = (const char *)data + 1, .len = 2 } };
        ok = HOST->set_output(ctx, W_DST, &t, &error);
    } else if (mode.as.s.len == 4 && memcmp(mode.as.s.ptr, "loop", 4) == 0) {
        static tines_value self_list;
        self_list.type = TINES_TYPE_LIST;
        self_list.as.list.items = &self_list;
        self_list.as.list.len = 1;
        ok = HOST->set_output(ctx, W_DST, &self_list, &error);
    } else if (mode.as.s.len == 4 && memcmp(mode.as.s.ptr, "skip", 4) == 0) {
        return TINES_SKIPPED;
    } else {
        tines_value src;
        if (!HOST->get_input(ctx, W_SRC, &src)) return TINES_FAILURE;
        ok = HOST->set_output(ctx, W_DST, &src, &error);
    }
    /* Copy the message first: it is valid only until the next host call. */
    char msg[256];
    size_t n = error.len < sizeof msg ? error.len : sizeof msg;
    if (n) memcpy(msg, error.ptr, n);
    tines_value okv = { .type = TINES_TYPE_BOOL, .as.b = ok };
    tines_value ev = { .type = TINES_TYPE_STRING, .as.s = { msg, n } };
    tines_str ignored;
    HOST->set_output(ctx, W_OK, &okv, &ignored);
    HOST->set_output(ctx, W_ERROR, &ev, &ignored);
    return TINES_SUCCESS;
}

static tines_status fine_tick(void *self, tines_ctx *ctx) {
    (void)self;
    (void)ctx;
    return TINES_SUCCESS;
}

#ifdef FAULT_STRING_DEFAULT
static const tines_value src_default = { .type = TINES_TYPE_STRING, .as.s = LIT("fast") };
#else
static const tines_value src_default = { .type = TINES_TYPE_FLOAT, .as.f = 1.5 };
#endif

#if defined(FAULT_NULL_PORT_NAME)
#define SRC_NAME { NULL, 3 }
#elif defined(FAULT_DUPLICATE_PORT)
#define SRC_NAME LIT("mode")
#elif defined(FAULT_SPACE_PORT_NAME)
#define SRC_NAME LIT("my src")
#else
#define SRC_NAME LIT("src")
#endif

#ifdef FAULT_GARBAGE_DEFAULT
#define SRC_DEFAULT ((const tines_value *)0x3000)
#else
#define SRC_DEFAULT (&src_default)
#endif

static const tines_port_spec writer_ports[] = {
    [W_SRC] = { .name = SRC_NAME, .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_IN, .default_value = SRC_DEFAULT,
                .doc = LIT("a number") },
    [W_MODE] = { .name = LIT("mode"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .doc = LIT("what to misuse") },
    [W_DST] = { .name = LIT("dst"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("copy") },
    [W_OK] = { .name = LIT("ok"), .type = TINES_TYPE_BOOL, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("accepted?") },
    [W_ERROR] = { .name = LIT("error"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_OUT, .optional = true,
                  .doc = LIT("the host's message") },
};

#if defined(FAULT_NULL_NODE_NAME)
#define WRITER_NAME { NULL, 6 }
#elif defined(FAULT_EMPTY_NODE_NAME)
#define WRITER_NAME { "", 0 }
#elif defined(FAULT_UTF8_NODE_NAME)
#define WRITER_NAME LIT("Wr\xff\xfeter")
#elif defined(FAULT_GARBAGE_NODE_NAME)
#define WRITER_NAME { (const char *)0x2000, 6 }
#else
#define WRITER_NAME LIT("Writer")
#endif

#ifdef FAULT_NULL_PORTS
#define WRITER_PORTS NULL
#else
#define WRITER_PORTS writer_ports
#endif

#ifdef FAULT_NULL_TICK
#define WRITER_TICK NULL
#else
#define WRITER_TICK writer_tick
#endif

#ifdef FAULT_NULL_HALT
#define WRITER_HALT NULL
#else
#define WRITER_HALT halt
#endif

static const tines_node_type nodes[] = {
    { .name = WRITER_NAME, .kind = TINES_KIND_ACTION, .doc = LIT("misuses the host API on purpose"),
      .ports = WRITER_PORTS, .n_ports = sizeof writer_ports / sizeof writer_ports[0], .create = create,
      .tick = WRITER_TICK, .halt = WRITER_HALT, .destroy = destroy },
#ifdef FAULT_DUPLICATE_NODE
    { .name = LIT("Writer"), .kind = TINES_KIND_ACTION, .doc = LIT("again"), .create = create, .tick = fine_tick,
      .halt = halt, .destroy = destroy },
#else
    { .name = LIT("Fine"), .kind = TINES_KIND_ACTION, .doc = LIT("SUCCESS"), .create = create, .tick = fine_tick,
      .halt = halt, .destroy = destroy },
#endif
};

/* A robot whose functions do nothing; the loader only checks the table. */
static bool r_state(void *s, tines_robot_state *o, tines_str *e) { (void)s; (void)e; memset(o, 0, sizeof *o); return true; }
static bool r_move(void *s, const tines_pose *t, double a, double b, double c, tines_str *e) {
    (void)s; (void)t; (void)a; (void)b; (void)c; (void)e; return true;
}
static bool r_vel(void *s, const tines_twist *t, double a, double b, tines_str *e) {
    (void)s; (void)t; (void)a; (void)b; (void)e; return true;
}
static bool r_stop(void *s, tines_str *e) { (void)s; (void)e; return true; }

static const tines_robot_vtable robot_vtable = {
    .struct_size = sizeof(tines_robot_vtable),
    .state = r_state,
#ifdef FAULT_ROBOT_NULL_FN
    .move_to = NULL,
#else
    .move_to = r_move,
#endif
    .move_velocity = r_vel,
    .stop = r_stop,
};

/* A force/torque sensor that always reads F = (3, 4, 0) N: |F| = 5. */
static size_t ft_read(void *s, tines_ft_sample *out, size_t capacity, double timeout) {
    (void)s;
    (void)timeout;
    size_t n = capacity < 4 ? capacity : 4;
    for (size_t i = 0; i < n; i++) {
        tines_ft_sample x = { .stamp = 0.001 * (double)i, .force = { 3.0, 4.0, 0.0 }, .torque = { 0.0, 0.0, 0.0 } };
        out[i] = x;
    }
    return n;
}
static bool ft_tare(void *s, tines_str *e) { (void)s; (void)e; return true; }
static tines_ft_health ft_health(void *s, tines_str *d) { (void)s; *d = tines_str_from("fine"); return TINES_FT_HEALTHY; }
static double ft_rate(void *s) { (void)s; return 1000.0; }

static const tines_ft_vtable ft_vtable = {
    .struct_size = sizeof(tines_ft_vtable), .read = ft_read, .tare = ft_tare, .health = ft_health, .rate_hz = ft_rate,
};

/* A camera whose every frame is 2 x 3 pixels, RGB 0..17, depth 0.5 m everywhere. */
static const uint8_t cam_rgb[18] = { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17 };
static const float cam_depth[6] = { 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f };
static const size_t cam_rgb_shape[3] = { 2, 3, 3 };
static const size_t cam_depth_shape[2] = { 2, 3 };
static int cam_released;

static bool cam_capture(void *s, tines_frame *out, tines_str *e) {
    (void)s;
    (void)e;
    memset(out, 0, sizeof *out);
    out->stamp = 1.25;
    out->rgb = (tines_tensor){ .dtype = TINES_DTYPE_U8, .shape = cam_rgb_shape, .ndim = 3, .data = cam_rgb, .len = 18 };
    out->depth = (tines_tensor){ .dtype = TINES_DTYPE_F32, .shape = cam_depth_shape, .ndim = 2, .data = cam_depth, .len = 6 };
    out->intrinsics = (tines_intrinsics){ .fx = 100, .fy = 100, .cx = 1.5, .cy = 1, .width = 3, .height = 2 };
    out->camera_to_robot.orientation[3] = 1.0;
    out->token = &cam_released;
    return true;
}
static void cam_release(void *s, void *token) { (void)s; (*(int *)token)++; }

static const tines_camera_vtable cam_vtable = {
    .struct_size = sizeof(tines_camera_vtable), .capture = cam_capture, .release_frame = cam_release,
};

static void *svc_create(const tines_host_api *host, tines_init *init) {
    (void)host;
    (void)init;
    return malloc(1);
}

static const tines_service_type services[] = {
#ifdef FAULT_NULL_VTABLE
    { .name = LIT("FaultyRobot"), .interface = TINES_ROBOT_INTERFACE, .doc = LIT("no table"), .create = svc_create,
      .vtable = NULL, .destroy = destroy },
#elif defined(FAULT_ROBOT_V1)
    /* Built against Robot version 1 (the fork's roll and pitch): same table size, old version. */
    { .name = LIT("FaultyRobot"), .interface = { LIT("Robot"), 1, (uint32_t)sizeof(tines_robot_vtable) },
      .doc = LIT("old robot"), .create = svc_create, .vtable = &robot_vtable, .destroy = destroy },
#else
    { .name = LIT("FaultyRobot"), .interface = TINES_ROBOT_INTERFACE, .doc = LIT("does nothing"), .create = svc_create,
      .vtable = &robot_vtable, .destroy = destroy },
#endif
    { .name = LIT("FaultyFt"), .interface = TINES_FT_INTERFACE, .doc = LIT("reads |F| = 5 N"), .create = svc_create,
      .vtable = &ft_vtable, .destroy = destroy },
    { .name = LIT("FaultyCamera"), .interface = TINES_CAMERA_INTERFACE, .doc = LIT("2 x 3 frames"), .create = svc_create,
      .vtable = &cam_vtable, .destroy = destroy },
};

#if defined(FAULT_NULL_PLUGIN_NAME)
#define PLUGIN_NAME { NULL, 6 }
#elif defined(FAULT_EMPTY_PLUGIN_NAME)
#define PLUGIN_NAME { "", 0 }
#elif defined(FAULT_UTF8_PLUGIN_NAME)
#define PLUGIN_NAME LIT("fa\xc3\x28ulty")
#else
#define PLUGIN_NAME LIT("faulty")
#endif

static const tines_plugin_descriptor descriptor = {
    TINES_ABI_VERSION,
    TINES_DESCRIPTOR_SIZES,
    .name = PLUGIN_NAME,
    .version = LIT("0.1.0"),
#if defined(FAULT_NULL_NODES)
    .nodes = NULL,
#elif defined(FAULT_GARBAGE_NODES)
    .nodes = (const tines_node_type *)0x1000, /* an address nothing is mapped at */
#else
    .nodes = nodes,
#endif
#ifdef FAULT_HUGE_COUNT
    .n_nodes = (size_t)1 << 40,
#else
    .n_nodes = sizeof nodes / sizeof nodes[0],
#endif
#ifdef FAULT_NULL_SERVICES
    .services = NULL,
#else
    .services = services,
#endif
    .n_services = sizeof services / sizeof services[0],
};

#ifdef FAULT_CRASH_ON_LOAD
/* Runs inside dlopen, before the host can look at anything. */
__attribute__((constructor)) void tines_faulty_crash_on_load(void);
__attribute__((constructor)) void tines_faulty_crash_on_load(void) {
    /* A real fault (raise() would be swallowed by Rust's own SIGSEGV handler): the
     * address is loaded at run time so the compiler cannot drop the store. */
    volatile uintptr_t address = 8;
    *(volatile int *)address = 1;
}
#endif

#ifdef FAULT_CRASH_IN_ENTRY
const tines_plugin_descriptor *tines_plugin_entry(void);
const tines_plugin_descriptor *tines_plugin_entry(void) { abort(); }
#else
const tines_plugin_descriptor *tines_plugin_entry(void);
const tines_plugin_descriptor *tines_plugin_entry(void) {
#ifdef FAULT_NULL_DESCRIPTOR
    return NULL;
#else
    return &descriptor;
#endif
}
#endif
