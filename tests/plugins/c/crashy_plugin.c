/*
 * crashy: a plugin that fails the worst ways a plugin can, for the isolation tests
 * (`isolate: process`).
 *
 *   cc -std=c11 -shared -fPIC -I core/abi/include tests/plugins/c/crashy_plugin.c -o libcrashy.so
 *
 * Crash  (action)  in how: string = "none"; in after: int = 1; out ticks: int.
 *                  Counts its ticks and writes the count; from the `after`-th tick on it
 *                  does what `how` says: "segv" writes through NULL, "abort" aborts,
 *                  "exit" calls exit(7), "hang" never returns, "running" returns
 *                  RUNNING, "fail" fails with a reason, "none" succeeds. Logs each tick.
 * Double (action)  in input: tensor (f32); out output: tensor. output = 2 * input.
 * RobotX (action)  in robot: string = "robot"; out x: float. Looks the Robot service up
 *                  when created; each tick reads its state, writes the fork's x, and
 *                  calls stop. Under isolation the service is the host's, proxied.
 */
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "tines_plugin.h"

#define LIT(s) { (s), sizeof(s) - 1 }

static const tines_host_api *HOST;
static const tines_interface ROBOT = TINES_ROBOT_INTERFACE;
static const tines_interface CAMERA = TINES_CAMERA_INTERFACE;

typedef struct crash {
    long long ticks;
} crash;

static void *crash_create(const tines_host_api *host, tines_init *init) {
    (void)init;
    HOST = host;
    crash *self = calloc(1, sizeof *self);
    if (!self) host->init_error(init, tines_str_from("out of memory"));
    return self;
}

static bool is(tines_str s, const char *lit) { return s.len == strlen(lit) && memcmp(s.ptr, lit, s.len) == 0; }

static tines_status crash_tick(void *p, tines_ctx *ctx) {
    crash *self = p;
    self->ticks++;
    tines_value out = { .type = TINES_TYPE_INT, .as.i = self->ticks };
    tines_str err;
    HOST->set_output(ctx, 2, &out, &err);
    HOST->log(TINES_LEVEL_INFO, tines_str_from("crashy"), tines_str_from("crash tick"), tines_str_from("isolated=yes"));
    tines_value how, after;
    if (!HOST->get_input(ctx, 0, &how) || how.type != TINES_TYPE_STRING) return TINES_FAILURE;
    if (!HOST->get_input(ctx, 1, &after) || after.type != TINES_TYPE_INT) return TINES_FAILURE;
    if (self->ticks < after.as.i) return TINES_SUCCESS;
    if (is(how.as.s, "segv")) {
        volatile int *nowhere = NULL;
        *nowhere = 1;
    } else if (is(how.as.s, "abort")) {
        abort();
    } else if (is(how.as.s, "exit")) {
        exit(7);
    } else if (is(how.as.s, "hang")) {
        for (;;) {
            struct timespec t = { 1, 0 };
            nanosleep(&t, NULL);
        }
    } else if (is(how.as.s, "running")) {
        return TINES_RUNNING;
    } else if (is(how.as.s, "fail")) {
        HOST->set_failure(ctx, tines_str_from("crashy failed on purpose"));
        return TINES_FAILURE;
    }
    return TINES_SUCCESS;
}

static void crash_halt(void *p, tines_ctx *ctx) {
    (void)ctx;
    ((crash *)p)->ticks = 0;
}

static void destroy(void *p) { free(p); }
static void no_halt(void *p, tines_ctx *ctx) { (void)p; (void)ctx; }

static tines_status double_tick(void *p, tines_ctx *ctx) {
    (void)p;
    tines_value in;
    if (!HOST->get_input(ctx, 0, &in) || in.type != TINES_TYPE_TENSOR || in.as.tensor.dtype != TINES_DTYPE_F32) {
        HOST->set_failure(ctx, tines_str_from("input is not an f32 tensor"));
        return TINES_FAILURE;
    }
    size_t n = in.as.tensor.len;
    float *data = malloc(n ? n * sizeof(float) : 1);
    if (!data) return TINES_FAILURE;
    const float *src = in.as.tensor.data;
    for (size_t i = 0; i < n; i++) data[i] = 2.0f * src[i];
    tines_value out = { .type = TINES_TYPE_TENSOR,
                        .as.tensor = { .dtype = TINES_DTYPE_F32, .shape = in.as.tensor.shape, .ndim = in.as.tensor.ndim,
                                       .data = data, .len = n } };
    tines_str err = { NULL, 0 };
    bool ok = HOST->set_output(ctx, 1, &out, &err);
    free(data); /* the host copied it */
    if (!ok) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    return TINES_SUCCESS;
}

static void *double_create(const tines_host_api *host, tines_init *init) {
    (void)init;
    HOST = host;
    return malloc(1);
}

typedef struct robot_x {
    const tines_robot_vtable *vt;
    void *handle;
} robot_x;

static void *robot_x_create(const tines_host_api *host, tines_init *init) {
    HOST = host;
    tines_value name;
    if (!host->init_literal(init, 0, &name) || name.type != TINES_TYPE_STRING) {
        host->init_error(init, tines_str_from("`robot` must be a literal name"));
        return NULL;
    }
    tines_service_ref ref;
    if (!host->get_service(name.as.s, &ROBOT, &ref, NULL)) {
        host->init_error(init, tines_str_from("no Robot service by that name"));
        return NULL;
    }
    const tines_robot_vtable *vt = ref.vtable;
    if (vt->struct_size != sizeof(tines_robot_vtable)) {
        host->init_error(init, tines_str_from("Robot table of another size"));
        return NULL;
    }
    robot_x *self = malloc(sizeof *self);
    if (!self) return NULL;
    self->vt = vt;
    self->handle = ref.handle;
    return self;
}

static tines_status robot_x_tick(void *p, tines_ctx *ctx) {
    robot_x *self = p;
    tines_robot_state st;
    tines_str err = { NULL, 0 };
    if (!self->vt->state(self->handle, &st, &err)) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    if (!self->vt->stop(self->handle, &err)) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    tines_value x = { .type = TINES_TYPE_FLOAT, .as.f = st.pose.position[0] };
    return HOST->set_output(ctx, 1, &x, &err) ? TINES_SUCCESS : TINES_FAILURE;
}

static const tines_value robot_default = { .type = TINES_TYPE_STRING, .as.s = LIT("robot") };

static const tines_port_spec robot_x_ports[] = {
    { .name = LIT("robot"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &robot_default,
      .doc = LIT("the Robot service") },
    { .name = LIT("x"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("fork x, m") },
};

/* Look: captures a frame from the Camera `camera`, writes the mean of its RGB bytes, the
 * first depth and the width, and releases the frame. */
typedef struct look {
    const tines_camera_vtable *vt;
    void *handle;
} look;

static void *look_create(const tines_host_api *host, tines_init *init) {
    HOST = host;
    tines_service_ref ref;
    if (!host->get_service(tines_str_from("camera"), &CAMERA, &ref, NULL)) {
        host->init_error(init, tines_str_from("no Camera service `camera`"));
        return NULL;
    }
    look *self = malloc(sizeof *self);
    if (!self) return NULL;
    self->vt = ref.vtable;
    self->handle = ref.handle;
    return self;
}

static tines_status look_tick(void *p, tines_ctx *ctx) {
    look *self = p;
    tines_frame f;
    tines_str err = { NULL, 0 };
    if (!self->vt->capture(self->handle, &f, &err)) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    double sum = 0;
    const uint8_t *px = f.rgb.data;
    for (size_t i = 0; i < f.rgb.len; i++) sum += px[i];
    const float *d = f.depth.data;
    tines_value mean = { .type = TINES_TYPE_FLOAT, .as.f = f.rgb.len ? sum / (double)f.rgb.len : 0 };
    tines_value depth = { .type = TINES_TYPE_FLOAT, .as.f = f.depth.len ? d[0] : -1 };
    tines_value width = { .type = TINES_TYPE_INT, .as.i = f.intrinsics.width };
    HOST->set_output(ctx, 0, &mean, &err);
    HOST->set_output(ctx, 1, &depth, &err);
    HOST->set_output(ctx, 2, &width, &err);
    self->vt->release_frame(self->handle, f.token);
    return TINES_SUCCESS;
}

static const tines_port_spec look_ports[] = {
    { .name = LIT("mean"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("mean RGB byte") },
    { .name = LIT("depth"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("first depth, m") },
    { .name = LIT("width"), .type = TINES_TYPE_INT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("frame width") },
};

static const tines_value how_default = { .type = TINES_TYPE_STRING, .as.s = LIT("none") };
static const tines_value after_default = { .type = TINES_TYPE_INT, .as.i = 1 };

static const tines_port_spec crash_ports[] = {
    { .name = LIT("how"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &how_default,
      .doc = LIT("segv, abort, exit, hang, running, fail or none") },
    { .name = LIT("after"), .type = TINES_TYPE_INT, .dir = TINES_DIR_IN, .default_value = &after_default,
      .doc = LIT("the tick from which it misbehaves") },
    { .name = LIT("ticks"), .type = TINES_TYPE_INT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("ticks so far") },
};

static const tines_port_spec double_ports[] = {
    { .name = LIT("input"), .type = TINES_TYPE_TENSOR, .dir = TINES_DIR_IN, .doc = LIT("f32 tensor") },
    { .name = LIT("output"), .type = TINES_TYPE_TENSOR, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("2 * input") },
};

static const tines_node_type nodes[] = {
    { .name = LIT("Crash"), .kind = TINES_KIND_ACTION, .doc = LIT("misbehaves as told"), .ports = crash_ports,
      .n_ports = 3, .create = crash_create, .tick = crash_tick, .halt = crash_halt, .destroy = destroy },
    { .name = LIT("Double"), .kind = TINES_KIND_ACTION, .doc = LIT("output = 2 * input"), .ports = double_ports,
      .n_ports = 2, .create = double_create, .tick = double_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("RobotX"), .kind = TINES_KIND_ACTION, .doc = LIT("reads the robot's x"), .ports = robot_x_ports,
      .n_ports = 2, .create = robot_x_create, .tick = robot_x_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("Look"), .kind = TINES_KIND_ACTION, .doc = LIT("reads a camera frame"), .ports = look_ports,
      .n_ports = 3, .create = look_create, .tick = look_tick, .halt = no_halt, .destroy = destroy },
};

static const tines_plugin_descriptor descriptor = {
    TINES_ABI_VERSION, TINES_DESCRIPTOR_SIZES, .name = LIT("crashy"), .version = LIT("0.1.0"),
    .nodes = nodes, .n_nodes = 4, .services = NULL, .n_services = 0,
};

const tines_plugin_descriptor *tines_plugin_entry(void);
const tines_plugin_descriptor *tines_plugin_entry(void) { return &descriptor; }
