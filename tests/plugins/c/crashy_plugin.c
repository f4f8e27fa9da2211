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
 * MoveX  (action)  in robot: string = "robot"; in x: float. Sends the robot to (x, 0, 0.1).
 * Motion (action)  in robot: string = "robot"; out motion: int. The robot's motion state.
 *
 * Built with -DCRASHY_PROVIDER it is instead plugin `crashy-arm`, which provides services,
 * for the tests of services that run in an isolated plugin's process:
 * CrashyArm     (Robot)          config {"x": initial x}; it is wherever it was last sent,
 *                                except that a target x of -1 writes through NULL, -2 never
 *                                returns and -3 calls exit(3).
 * CrashyCounter (crashy/Counter) a plugin-defined interface: next() counts 1, 2, 3, ...
 * Count  (action)  in counter: string = "counter"; out n: int. Calls the counter's next().
 * Stall  (action)  never returns from its tick.
 * It also registers the enum ArmHome = 7.
 */
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <stdio.h>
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

/* Looks up the service named by the node's first port, a literal (`port` names it in the
 * error), of interface `iface` (`what` names it); false with the init error set. */
static bool named_service(const tines_host_api *host, tines_init *init, const char *port, const char *what,
                          const tines_interface *iface, tines_service_ref *ref) {
    char msg[128];
    tines_value name;
    if (!host->init_literal(init, 0, &name) || name.type != TINES_TYPE_STRING) {
        snprintf(msg, sizeof msg, "`%s` must be a literal name", port);
        host->init_error(init, tines_str_from(msg));
        return false;
    }
    if (!host->get_service(name.as.s, iface, ref, NULL)) {
        snprintf(msg, sizeof msg, "no %s service by that name", what);
        host->init_error(init, tines_str_from(msg));
        return false;
    }
    return true;
}

static void *robot_x_create(const tines_host_api *host, tines_init *init) {
    HOST = host;
    tines_service_ref ref;
    if (!named_service(host, init, "robot", "Robot", &ROBOT, &ref)) return NULL;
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

static const tines_port_spec move_x_ports[] = {
    { .name = LIT("robot"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &robot_default,
      .doc = LIT("the Robot service") },
    { .name = LIT("x"), .type = TINES_TYPE_FLOAT, .dir = TINES_DIR_IN, .doc = LIT("target x, m") },
};

static tines_status move_x_tick(void *p, tines_ctx *ctx) {
    robot_x *self = p;
    tines_value x;
    if (!HOST->get_input(ctx, 1, &x) || x.type != TINES_TYPE_FLOAT) return TINES_FAILURE;
    tines_pose target = { .position = { x.as.f, 0, 0.1 }, .orientation = { 0, 0, 0, 1 } };
    tines_str err = { NULL, 0 };
    if (!self->vt->move_to(self->handle, &target, 0.1, 1.0, 0, &err)) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    return TINES_SUCCESS;
}

static const tines_port_spec motion_ports[] = {
    { .name = LIT("robot"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &robot_default,
      .doc = LIT("the Robot service") },
    { .name = LIT("motion"), .type = TINES_TYPE_INT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("tines_motion") },
};

static tines_status motion_tick(void *p, tines_ctx *ctx) {
    robot_x *self = p;
    tines_robot_state st;
    tines_str err = { NULL, 0 };
    if (!self->vt->state(self->handle, &st, &err)) {
        HOST->set_failure(ctx, err);
        return TINES_FAILURE;
    }
    tines_value m = { .type = TINES_TYPE_INT, .as.i = st.motion };
    return HOST->set_output(ctx, 1, &m, &err) ? TINES_SUCCESS : TINES_FAILURE;
}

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

#ifndef CRASHY_PROVIDER
static const tines_node_type nodes[] = {
    { .name = LIT("Crash"), .kind = TINES_KIND_ACTION, .doc = LIT("misbehaves as told"), .ports = crash_ports,
      .n_ports = 3, .create = crash_create, .tick = crash_tick, .halt = crash_halt, .destroy = destroy },
    { .name = LIT("Double"), .kind = TINES_KIND_ACTION, .doc = LIT("output = 2 * input"), .ports = double_ports,
      .n_ports = 2, .create = double_create, .tick = double_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("RobotX"), .kind = TINES_KIND_ACTION, .doc = LIT("reads the robot's x"), .ports = robot_x_ports,
      .n_ports = 2, .create = robot_x_create, .tick = robot_x_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("Look"), .kind = TINES_KIND_ACTION, .doc = LIT("reads a camera frame"), .ports = look_ports,
      .n_ports = 3, .create = look_create, .tick = look_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("MoveX"), .kind = TINES_KIND_ACTION, .doc = LIT("moves the robot to x"), .ports = move_x_ports,
      .n_ports = 2, .create = robot_x_create, .tick = move_x_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("Motion"), .kind = TINES_KIND_ACTION, .doc = LIT("the robot's motion"), .ports = motion_ports,
      .n_ports = 2, .create = robot_x_create, .tick = motion_tick, .halt = no_halt, .destroy = destroy },
};

static const tines_plugin_descriptor descriptor = {
    TINES_ABI_VERSION, TINES_DESCRIPTOR_SIZES, .name = LIT("crashy"), .version = LIT("0.1.0"),
    .nodes = nodes, .n_nodes = 6, .services = NULL, .n_services = 0,
};
#else
/* ---- crashy-arm: services in an isolated plugin's process ---- */

typedef struct arm {
    double x;
    _Atomic int motion;
} arm;

static void *arm_create(const tines_host_api *host, tines_init *init) {
    HOST = host;
    arm *self = calloc(1, sizeof *self);
    if (!self) return NULL;
    self->x = 0.25;
    tines_str cfg = host->init_config(init);
    char buf[256] = { 0 };
    memcpy(buf, cfg.ptr, cfg.len < sizeof buf - 1 ? cfg.len : sizeof buf - 1);
    const char *at = strstr(buf, "\"x\":");
    if (at) self->x = strtod(at + 4, NULL);
    if (self->x < -10 || self->x > 10) {
        char msg[96];
        snprintf(msg, sizeof msg, "`x`: %g is outside the workspace (-10 to 10 m)", self->x);
        host->init_error(init, tines_str_from(msg));
        free(self);
        return NULL;
    }
    self->motion = TINES_MOTION_IDLE;
    return self;
}

static bool arm_state(void *p, tines_robot_state *out, tines_str *error) {
    (void)error;
    arm *self = p;
    memset(out, 0, sizeof *out);
    out->pose.position[0] = self->x;
    out->pose.position[2] = 0.1;
    out->pose.orientation[3] = 1;
    out->motion = self->motion;
    for (int i = 0; i < 3; i++) {
        out->workspace_min[i] = -1;
        out->workspace_max[i] = 1;
    }
    out->max_speed = 0.5;
    out->max_angular_speed = 1;
    return true;
}

static bool arm_move_to(void *p, const tines_pose *target, double v, double w, double f, tines_str *error) {
    (void)v; (void)w; (void)f; (void)error;
    arm *self = p;
    if (target->position[0] == -1) {
        volatile int *nowhere = NULL;
        *nowhere = 1;
    } else if (target->position[0] == -2) {
        for (;;) {
            struct timespec ts = { 1, 0 };
            nanosleep(&ts, NULL);
        }
    } else if (target->position[0] == -3) {
        exit(3);
    }
    self->x = target->position[0];
    self->motion = TINES_MOTION_REACHED;
    return true;
}

static bool arm_move_velocity(void *p, const tines_twist *twist, double d, double f, tines_str *error) {
    (void)p; (void)twist; (void)d; (void)f;
    *error = tines_str_from("CrashyArm moves only to targets");
    return false;
}

static bool arm_stop(void *p, tines_str *error) {
    (void)error;
    ((arm *)p)->motion = TINES_MOTION_STOPPED;
    return true;
}

static const tines_robot_vtable arm_vtable = { sizeof(tines_robot_vtable), arm_state, arm_move_to, arm_move_velocity, arm_stop };

typedef struct counter_vtable {
    uint32_t struct_size;
    long long (*next)(void *self);
} counter_vtable;

static void *counter_create(const tines_host_api *host, tines_init *init) {
    (void)init;
    HOST = host;
    return calloc(1, sizeof(_Atomic long long));
}

static long long counter_next(void *p) { return ++*(_Atomic long long *)p; }

static const counter_vtable counter_table = { sizeof(counter_vtable), counter_next };

typedef struct count {
    const counter_vtable *vt;
    void *handle;
} count;

static void *count_create(const tines_host_api *host, tines_init *init) {
    HOST = host;
    static const tines_interface counter = { LIT("crashy/Counter"), 1, sizeof(counter_vtable) };
    tines_service_ref ref;
    if (!named_service(host, init, "counter", "crashy/Counter", &counter, &ref)) return NULL;
    count *self = malloc(sizeof *self);
    if (!self) return NULL;
    self->vt = ref.vtable;
    self->handle = ref.handle;
    return self;
}

static tines_status count_tick(void *p, tines_ctx *ctx) {
    count *self = p;
    tines_value n = { .type = TINES_TYPE_INT, .as.i = self->vt->next(self->handle) };
    tines_str err;
    return HOST->set_output(ctx, 1, &n, &err) ? TINES_SUCCESS : TINES_FAILURE;
}

static tines_status stall_tick(void *p, tines_ctx *ctx) {
    (void)p; (void)ctx;
    for (;;) {
        struct timespec ts = { 1, 0 };
        nanosleep(&ts, NULL);
    }
    return TINES_RUNNING;
}

static const tines_value counter_default = { .type = TINES_TYPE_STRING, .as.s = LIT("counter") };

static const tines_port_spec count_ports[] = {
    { .name = LIT("counter"), .type = TINES_TYPE_STRING, .dir = TINES_DIR_IN, .default_value = &counter_default,
      .doc = LIT("the crashy/Counter service") },
    { .name = LIT("n"), .type = TINES_TYPE_INT, .dir = TINES_DIR_OUT, .optional = true, .doc = LIT("its next count") },
};

static const tines_node_type nodes[] = {
    { .name = LIT("Count"), .kind = TINES_KIND_ACTION, .doc = LIT("counts with the counter"), .ports = count_ports,
      .n_ports = 2, .create = count_create, .tick = count_tick, .halt = no_halt, .destroy = destroy },
    { .name = LIT("Stall"), .kind = TINES_KIND_ACTION, .doc = LIT("never returns"), .ports = NULL,
      .n_ports = 0, .create = double_create, .tick = stall_tick, .halt = no_halt, .destroy = destroy },
};

static const tines_service_type services[] = {
    { .name = LIT("CrashyArm"), .interface = TINES_ROBOT_INTERFACE, .doc = LIT("a robot that crashes on request"),
      .create = arm_create, .vtable = &arm_vtable, .destroy = destroy },
    { .name = LIT("CrashyCounter"), .interface = { LIT("crashy/Counter"), 1, sizeof(counter_vtable) }, .doc = LIT("counts"),
      .create = counter_create, .vtable = &counter_table, .destroy = destroy },
};

static const tines_plugin_descriptor descriptor = {
    TINES_ABI_VERSION, TINES_DESCRIPTOR_SIZES, .name = LIT("crashy-arm"), .version = LIT("0.1.0"),
    .nodes = nodes, .n_nodes = 2, .services = services, .n_services = 2,
};

static const tines_enum_value enums[] = { { LIT("ArmHome"), 7 } };

const tines_enum_value *tines_plugin_enums(size_t *count);
const tines_enum_value *tines_plugin_enums(size_t *count) {
    *count = 1;
    return enums;
}
#endif

const tines_plugin_descriptor *tines_plugin_entry(void);
const tines_plugin_descriptor *tines_plugin_entry(void) { return &descriptor; }
