/*
 * tines plugin ABI, version 2.
 *
 * A plugin is a shared library exporting one symbol,
 *
 *     const tines_plugin_descriptor *tines_plugin_entry(void);
 *
 * which returns a descriptor of static lifetime: the plugin's name and version, the node
 * types it defines (with their ports) and the services (drivers) it provides. The host
 * checks `abi_version` and the struct sizes before touching anything else, and refuses a
 * mismatch naming the file and both versions.
 *
 * Everything crossing the boundary is a plain C type. Strings are UTF-8 (pointer,
 * length), not NUL-terminated. Values the host hands to a plugin (port inputs, tensors)
 * are views valid until the call returns; values a plugin hands to the host are copied
 * by the host before the call returns. Nothing allocated on one side is freed on the
 * other.
 *
 * Threads: node functions are called on the thread that ticks the tree. Host API
 * functions that take no context (log, span_*, now, service lookup) may be called from
 * any thread.
 */
#ifndef TINES_PLUGIN_H
#define TINES_PLUGIN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TINES_ABI_VERSION 2u
#define TINES_ENTRY_SYMBOL "tines_plugin_entry"

/* ---- Basic types ------------------------------------------------------------------ */

typedef struct tines_str {
    const char *ptr; /* UTF-8, not NUL-terminated; may be NULL when len == 0 */
    size_t len;
} tines_str;

/* SKIPPED ("did not run") is set by preconditions and decorators; a leaf that returns it
 * fails with a reason saying so, as built-in leaves do. */
typedef enum tines_status {
    TINES_SUCCESS = 0,
    TINES_FAILURE = 1,
    TINES_RUNNING = 2,
    TINES_SKIPPED = 3
} tines_status;

typedef enum tines_type {
    TINES_TYPE_BOOL = 0,
    TINES_TYPE_INT = 1,
    TINES_TYPE_FLOAT = 2,
    TINES_TYPE_STRING = 3,
    TINES_TYPE_POSE = 4,
    TINES_TYPE_TENSOR = 5,
    TINES_TYPE_LIST = 6,
    TINES_TYPE_ANY = 7
} tines_type;

typedef enum tines_dir { TINES_DIR_IN = 0, TINES_DIR_OUT = 1, TINES_DIR_INOUT = 2 } tines_dir;

typedef enum tines_kind { TINES_KIND_ACTION = 0, TINES_KIND_CONDITION = 1, TINES_KIND_DECORATOR = 2 } tines_kind;

typedef enum tines_dtype { TINES_DTYPE_F32 = 0, TINES_DTYPE_U8 = 1 } tines_dtype;

typedef enum tines_level {
    TINES_LEVEL_ERROR = 0,
    TINES_LEVEL_WARN = 1,
    TINES_LEVEL_INFO = 2,
    TINES_LEVEL_DEBUG = 3,
    TINES_LEVEL_TRACE = 4
} tines_level;

/* Position in metres and unit quaternion (x, y, z, w). */
typedef struct tines_pose {
    double position[3];
    double orientation[4];
} tines_pose;

/* A dense row-major tensor: images are H x W x C, force windows [N]. `data` holds
 * `len` elements of `dtype`; the product of `shape` equals `len`. */
typedef struct tines_tensor {
    tines_dtype dtype;
    const size_t *shape;
    size_t ndim;
    const void *data;
    size_t len;
} tines_tensor;

struct tines_value;

typedef struct tines_list {
    const struct tines_value *items;
    size_t len;
} tines_list;

typedef struct tines_value {
    tines_type type; /* never TINES_TYPE_ANY in a value */
    union {
        bool b;
        int64_t i;
        double f;
        tines_str s;
        tines_pose pose;
        tines_tensor tensor;
        tines_list list;
    } as;
} tines_value;

/* ---- The host API ----------------------------------------------------------------- */

typedef struct tines_ctx tines_ctx;   /* one node's tick or halt */
typedef struct tines_init tines_init; /* one node's or service's creation */

/* An interface a service implements: name, version of its function table, and the
 * table's size. The host hands a service to a caller only when all three match what the
 * caller asks for, so a plugin built against another version of an interface gets a
 * clear error instead of calling through the wrong table. Plugin-defined interfaces
 * follow the same rule (name them "<plugin>/<Interface>", e.g. "tines-sim/World"). */
typedef struct tines_interface {
    tines_str name;
    uint32_t version;
    uint32_t vtable_size;
} tines_interface;

#define TINES_ROBOT_VERSION 2u /* 2: Cartesian tool pose and twist (1: fork roll/pitch) */
#define TINES_CAMERA_VERSION 1u
#define TINES_FT_VERSION 1u

typedef struct tines_service_ref {
    const void *vtable; /* the interface's function table, e.g. tines_robot_vtable */
    void *handle;       /* the service instance, first argument of every vtable call */
} tines_service_ref;

/* One field of a typed event (host->event). */
typedef struct tines_field {
    tines_str key;
    tines_value value;
} tines_field;

typedef struct tines_host_api {
    uint32_t abi_version;
    uint32_t struct_size;

    /* Ports, during tick or halt. get_input returns false when the port is unbound or its
     * entry holds nothing yet; the view is valid until the tick returns. */
    bool (*get_input)(tines_ctx *ctx, uint32_t port, tines_value *out);
    /* Writes an output port; the host copies the value. Returns false (and fills
     * `error`, a view into host memory valid until the next host call) on a type error. */
    bool (*set_output)(tines_ctx *ctx, uint32_t port, const tines_value *value, tines_str *error);
    /* Why the node is about to return FAILURE; shown in the trace. */
    void (*set_failure)(tines_ctx *ctx, tines_str reason);
    /* Seconds since the run started, on the engine clock (simulated or monotonic). */
    double (*ctx_now)(tines_ctx *ctx);
    /* The node's tree path, e.g. "clear_plate/Sequence[1]/Probe". */
    tines_str (*ctx_path)(tines_ctx *ctx);

    /* Creation: literal port values (false when the port is an entry or unbound), the
     * node's path, the service's JSON configuration, and errors. */
    bool (*init_literal)(tines_init *init, uint32_t port, tines_value *out);
    tines_str (*init_path)(tines_init *init);
    tines_str (*init_config)(tines_init *init);
    void (*init_error)(tines_init *init, tines_str message);

    /* Looks up a configured service by name and interface ("Robot", "Camera",
     * "ForceTorque", or a plugin-defined one) with the version and vtable size the caller
     * was built for. False, with `error` (a view valid until the next host call on this
     * thread; may be NULL) saying why, when there is none or it does not match. */
    bool (*get_service)(tines_str name, const tines_interface *interface, tines_service_ref *out, tines_str *error);

    /* Engine clock, from any thread. */
    double (*now)(void);

    /* Tracing. Events and spans land in the host's subscriber; emitted during a node's
     * tick they nest under that node's span. `fields` is free text like "k=v k2=v2". */
    void (*log)(tines_level level, tines_str target, tines_str message, tines_str fields);
    uint64_t (*span_new)(tines_level level, tines_str target, tines_str name, tines_str fields);
    void (*span_enter)(uint64_t span);
    void (*span_exit)(uint64_t span);
    void (*span_close)(uint64_t span);

    /* The directory of the file that configured this node (its tree file) or service
     * (its config file): relative paths in ports and configuration are relative to it. */
    tines_str (*init_base_dir)(tines_init *init);

    /* A typed event: `name` says what happened ("probe_contact"), `fields` are `n_fields`
     * keys with values, kept typed in the run record (not formatted into text). The host
     * copies everything before it returns; `fields` may be NULL when `n_fields` is 0.
     * Any thread, like `log`; sent during a tick, it belongs to the ticking node. */
    void (*event)(tines_level level, tines_str target, tines_str name, const tines_field *fields, size_t n_fields);
} tines_host_api;

/* ---- Node types ------------------------------------------------------------------- */

typedef struct tines_port_spec {
    tines_str name;
    tines_type type;
    tines_dir dir;
    const tines_value *default_value; /* NULL: none */
    bool optional;                    /* an optional input may be left out without default */
    tines_str doc;
} tines_port_spec;

typedef struct tines_node_type {
    tines_str name;
    tines_kind kind;
    tines_str doc;
    const tines_port_spec *ports;
    size_t n_ports;
    /* Returns the instance, or NULL after calling host->init_error. Called when the tree
     * loads, so a bad model path or a missing service is a load-time error. */
    void *(*create)(const tines_host_api *host, tines_init *init);
    tines_status (*tick)(void *self, tines_ctx *ctx);
    /* Called once when the tree stops caring about a RUNNING instance. */
    void (*halt)(void *self, tines_ctx *ctx);
    void (*destroy)(void *self);
} tines_node_type;

/* ---- Services --------------------------------------------------------------------- */

typedef struct tines_service_type {
    tines_str name;            /* the type named in config, e.g. "SimRobot" */
    tines_interface interface; /* what it implements, e.g. {"Robot", TINES_ROBOT_VERSION, sizeof(tines_robot_vtable)} */
    tines_str doc;
    /* Reads host->init_config (JSON) and returns the instance, or NULL after init_error. */
    void *(*create)(const tines_host_api *host, tines_init *init);
    const void *vtable; /* the interface's function table for this type */
    void (*destroy)(void *self);
} tines_service_type;

/* Robot: Cartesian control of a tool frame (the robot's tool centre point), in the robot
 * frame (z up). Poses are tines_pose (position in metres, unit quaternion x, y, z, w);
 * speeds in m/s and rad/s. What the tool frame's axes mean is the application's
 * convention, not the core's (feeding: plugins/feeding-api's `fork` module).
 * Calls return false and fill `error` (valid until the next call) on failure. */

/* A velocity of the tool frame, both parts in the robot frame: `linear` is the tool
 * origin's velocity (m/s), `angular` the angular velocity vector (rad/s, axis times rate). */
typedef struct tines_twist {
    double linear[3];
    double angular[3];
} tines_twist;

typedef enum tines_motion {
    TINES_MOTION_IDLE = 0,
    TINES_MOTION_MOVING = 1,
    TINES_MOTION_REACHED = 2,
    TINES_MOTION_GUARD_TRIPPED = 3,
    TINES_MOTION_STOPPED = 4,
    TINES_MOTION_FAULT = 5
} tines_motion;

typedef struct tines_robot_state {
    double stamp; /* engine clock, seconds */
    tines_pose pose;      /* the tool frame in the robot frame */
    tines_twist velocity; /* the tool frame's current twist */
    tines_motion motion;
    double guard_force; /* force that tripped the guard, N (when GUARD_TRIPPED) */
    double workspace_min[3];
    double workspace_max[3];
    double max_speed;
    double max_angular_speed;
} tines_robot_state;

typedef struct tines_robot_vtable {
    uint32_t struct_size;
    bool (*state)(void *self, tines_robot_state *out, tines_str *error);
    /* Moves to `target`; stops within one control period when the sensed force exceeds
     * force_limit (N, <= 0: no guard). Returns at once; watch `state`. A guarded move is
     * refused (false, error naming the sensor) while the guard's force reading is stale,
     * and a guarded motion stops with TINES_MOTION_FAULT once it goes stale. The target's
     * orientation must be a unit quaternion (within 1e-6); a driver refuses others. */
    bool (*move_to)(void *self, const tines_pose *target, double max_speed, double max_angular_speed, double force_limit, tines_str *error);
    /* Twist command held for `duration` seconds, guarded likewise. */
    bool (*move_velocity)(void *self, const tines_twist *twist, double duration, double force_limit, tines_str *error);
    /* Stops immediately. */
    bool (*stop)(void *self, tines_str *error);
} tines_robot_vtable;

/* Camera: frames with timestamps, intrinsics and extrinsics. A frame's tensors stay
 * valid until release_frame. */
typedef struct tines_intrinsics {
    double fx, fy, cx, cy;
    uint32_t width, height;
} tines_intrinsics;

typedef struct tines_frame {
    double stamp;
    tines_tensor rgb;   /* H x W x 3, u8 */
    tines_tensor depth; /* H x W, f32 metres along the optical axis; len 0 if none */
    tines_intrinsics intrinsics;
    tines_pose camera_to_robot; /* OpenCV axes: x right, y down, z forward */
    void *token;                /* passed back to release_frame */
} tines_frame;

typedef struct tines_camera_vtable {
    uint32_t struct_size;
    bool (*capture)(void *self, tines_frame *out, tines_str *error);
    void (*release_frame)(void *self, void *token);
} tines_camera_vtable;

/* Force/torque: timestamped 6-axis samples, streamed by the driver's own thread. */
typedef struct tines_ft_sample {
    double stamp; /* engine clock, seconds */
    double force[3];
    double torque[3];
} tines_ft_sample;

typedef enum tines_ft_health { TINES_FT_HEALTHY = 0, TINES_FT_STALE = 1, TINES_FT_NOT_STARTED = 2, TINES_FT_FAULT = 3 } tines_ft_health;

typedef struct tines_ft_vtable {
    uint32_t struct_size;
    /* Moves up to `capacity` samples not yet read into `out`, oldest first; returns how
     * many. Waits up to `timeout` seconds for the first one (0: do not wait). */
    size_t (*read)(void *self, tines_ft_sample *out, size_t capacity, double timeout);
    bool (*tare)(void *self, tines_str *error);
    tines_ft_health (*health)(void *self, tines_str *detail);
    double (*rate_hz)(void *self);
} tines_ft_vtable;

/* The core interfaces as a service type declares them and a client asks for them:
 *     .interface = TINES_ROBOT_INTERFACE                       (in a tines_service_type)
 *     static const tines_interface robot = TINES_ROBOT_INTERFACE;
 *     host->get_service(name, &robot, &ref, &error);           (in a node's create) */
#define TINES_ROBOT_INTERFACE { { "Robot", 5 }, TINES_ROBOT_VERSION, (uint32_t)sizeof(tines_robot_vtable) }
#define TINES_CAMERA_INTERFACE { { "Camera", 6 }, TINES_CAMERA_VERSION, (uint32_t)sizeof(tines_camera_vtable) }
#define TINES_FT_INTERFACE { { "ForceTorque", 11 }, TINES_FT_VERSION, (uint32_t)sizeof(tines_ft_vtable) }

/* ---- The descriptor --------------------------------------------------------------- */

typedef struct tines_plugin_descriptor {
    uint32_t abi_version;
    /* sizeof of each struct as the plugin was compiled, checked by the host. */
    uint32_t descriptor_size;
    uint32_t node_type_size;
    uint32_t port_spec_size;
    uint32_t value_size;
    uint32_t service_type_size;
    uint32_t host_api_size;
    tines_str name;
    tines_str version;
    const tines_node_type *nodes;
    size_t n_nodes;
    const tines_service_type *services;
    size_t n_services;
    /* Plugin-level hooks, both may be NULL. `init` runs once after the host has checked
     * the descriptor and before any node or service is created; returning false refuses
     * the plugin, with `*error` as the reason: plugin memory the host copies as soon as
     * init returns. `shutdown` runs once before the library is unloaded, after every node
     * and service it created has been destroyed. */
    bool (*init)(const tines_host_api *host, tines_str *error);
    void (*shutdown)(void);
} tines_plugin_descriptor;

#define TINES_DESCRIPTOR_SIZES                                                                              \
    (uint32_t)sizeof(tines_plugin_descriptor), (uint32_t)sizeof(tines_node_type), (uint32_t)sizeof(tines_port_spec), \
        (uint32_t)sizeof(tines_value), (uint32_t)sizeof(tines_service_type), (uint32_t)sizeof(tines_host_api)

typedef const tines_plugin_descriptor *(*tines_plugin_entry_fn)(void);

/* Optional second symbol: enum names the plugin registers, usable in int ports (`color: Red`),
 * Switch cases and scripts (BehaviorTree.CPP's registerScriptingEnum). A plugin that has
 * enums exports
 *     const tines_enum_value *tines_plugin_enums(size_t *count);
 * writing the table's length to *count and returning the table (static, owned by the
 * plugin). Names are identifiers; a name registered twice with different values is refused. */
#define TINES_ENUMS_SYMBOL "tines_plugin_enums"
typedef struct tines_enum_value {
    tines_str name;
    int64_t value;
} tines_enum_value;
typedef const tines_enum_value *(*tines_plugin_enums_fn)(size_t *count);

static inline tines_str tines_str_from(const char *s) {
    size_t n = 0;
    while (s && s[n]) n++;
    tines_str r = {s, n};
    return r;
}

#ifdef __cplusplus
}
#endif

#endif /* TINES_PLUGIN_H */
