/*
 * drystack's thin C layer over Bullet (double precision).
 *
 * Every function is `extern "C"`, takes an opaque `dsb_world*`, returns a
 * `dsb_status` and writes results through out-parameters. No C++ exception
 * crosses this boundary: each body is wrapped in try/catch.
 *
 * The shared structs below are plain doubles and 32-bit integers; the .cpp
 * file static_asserts their sizes, and the Rust side (bindgen) checks the
 * same layout in its generated tests.
 */
#ifndef DRYSTACK_SHIM_H
#define DRYSTACK_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum dsb_status {
    DSB_OK = 0,
    DSB_ERR_NULL = -1,
    DSB_ERR_BAD_BODY = -2,
    DSB_ERR_BAD_ARGUMENT = -3,
    DSB_ERR_BLOW_UP = -4,
    DSB_ERR_EXCEPTION = -5
} dsb_status;

/* Engine settings. Defaults (PyBullet's) live on the Rust side. */
typedef struct dsb_settings {
    double time_step;                        /* s */
    double gravity[3];                       /* m/s^2 */
    int32_t num_solver_iterations;
    int32_t solver_mode;                     /* btContactSolverInfo::m_solverMode bits */
    double erp;                              /* non-contact ERP */
    double erp2;                             /* contact ERP (multibody contacts) */
    double friction_erp;
    double global_cfm;
    double linear_slop;                      /* m */
    double warmstarting_factor;
    double articulated_warmstarting_factor;
    double least_squares_residual_threshold;
    double restitution_velocity_threshold;   /* m/s */
    double split_impulse_penetration_threshold; /* m */
    double split_impulse_turn_erp;
    double max_gyroscopic_force;
    double linear_damping;                   /* applied to each new body */
    double angular_damping;
    double ground_friction;
    double ground_margin;                    /* m, margin of the ground box */
    double aabb_padding;                     /* m, rigid engine: broadphase box growth
                                                (Bullet's gContactBreakingThreshold, 0.02,
                                                in the multibody engine) */
    double contact_reuse;                    /* m, rigid engine: a pair whose relative pose
                                                moved less than this (a point 0.1 m from the
                                                origin) since its last narrowphase query keeps
                                                its refreshed contact points; 0 = off */
    double friction_scale;                   /* rigid engine: every contact's friction
                                                coefficient times this (1 = as given) */
    int32_t split_impulse;
    int32_t force_update_all_aabbs;
    /* 0: PyBullet's multibody world (btMultiBody links, the exact mode).
     * 1: plain rigid bodies (btRigidBody in a btDiscreteDynamicsWorld). */
    int32_t engine;
    /* 0: PyBullet's shapes (hull in a compound in a compound, ground box in a
     * compound). 1: the hull itself in the centre-of-mass frame and the bare
     * ground box, with the same mass and inertia. */
    int32_t bare_shapes;
} dsb_settings;

#define DSB_ENGINE_MULTIBODY 0
#define DSB_ENGINE_RIGID 1

/* A pose of a body's centre-of-mass frame. */
typedef struct dsb_pose {
    double position[3];     /* m */
    double orientation[4];  /* unit quaternion, x y z w */
} dsb_pose;

/* Full kinematic state of a body as PyBullet reports it. */
typedef struct dsb_state {
    dsb_pose pose;
    double linear_velocity[3];   /* m/s, of the centre of mass, world frame */
    double angular_velocity[3];  /* rad/s, world frame */
} dsb_state;

/* A new convex-hull body. */
typedef struct dsb_hull_desc {
    const double* points;   /* 3*n_points doubles: hull points in the mesh frame, m */
    size_t n_points;
    double mass;            /* kg, > 0 */
    double com[3];          /* centre of mass in the mesh frame, m */
    double friction;        /* lateral friction coefficient */
    double margin;          /* collision margin, m */
    dsb_pose spawn;         /* pose of the mesh (link) frame at creation */
    /* 0: one convex hull of all the points (every rock until concave stones).
     * n > 0: a compound of n convex hulls; hull k holds the points from
     * piece_ends[k - 1] (0 for k = 0) up to piece_ends[k], which rise
     * strictly, and piece_ends[n - 1] == n_points. */
    const size_t* piece_ends;
    size_t n_pieces;
} dsb_hull_desc;

/* One contact point, as PyBullet's getContactPoints reports it. */
typedef struct dsb_contact {
    int32_t body_a;             /* the queried body */
    int32_t body_b;             /* the other body (0 = ground) */
    double position_on_a[3];    /* m, world */
    double position_on_b[3];    /* m, world */
    double normal_on_b[3];      /* unit, world, from B towards A */
    double distance;            /* m, negative = penetration */
    double normal_impulse;      /* N*s, applied in the last step */
} dsb_contact;

typedef struct dsb_world dsb_world;

/* Sizes as the C++ side sees them, so Rust can assert the layout agrees. */
size_t dsb_sizeof_settings(void);
size_t dsb_sizeof_pose(void);
size_t dsb_sizeof_state(void);
size_t dsb_sizeof_hull_desc(void);
size_t dsb_sizeof_contact(void);
/* 1 when btScalar is double. */
int32_t dsb_scalar_is_double(void);

/* Creates a world with the ground (body 0) already in it. */
dsb_status dsb_world_new(const dsb_settings* settings, dsb_world** out);
/* Frees the world and every body in it. NULL is accepted. */
void dsb_world_free(dsb_world* world);

/* Adds a dynamic convex hull, or a compound of hulls; *out_id receives its
 * body index (>= 1). */
dsb_status dsb_world_add_hull(dsb_world* world, const dsb_hull_desc* desc, int32_t* out_id);
dsb_status dsb_world_remove_body(dsb_world* world, int32_t id);
/* A static triangle mesh (a scanned ground) with its bounding-volume tree,
 * built once and shared, read only, by every world that adds it; safe to add
 * from several threads at once. Worlds keep what they use alive, so the
 * caller may free its handle at any time. */
typedef struct dsb_mesh dsb_mesh;

/* Copies n_vertices points (x y z, m, world frame) and n_triangles index
 * triples and builds the tree. */
dsb_status dsb_mesh_new(const double* vertices, size_t n_vertices, const uint32_t* triangles, size_t n_triangles,
                        dsb_mesh** out);
/* Releases the caller's handle. NULL is accepted. */
void dsb_mesh_free(dsb_mesh* mesh);
/* Adds the mesh as a static body with the ground's friction and margin;
 * *out_id receives its body index. */
dsb_status dsb_world_add_mesh(dsb_world* world, const dsb_mesh* mesh, int32_t* out_id);

/* One internal step of exactly settings.time_step.
 * Afterwards every dynamic body is checked: a non-finite pose or velocity, a
 * linear speed above max_linear_speed (m/s) or an angular speed above
 * max_angular_speed (rad/s) gives DSB_ERR_BLOW_UP with *bad_body set. */
dsb_status dsb_world_step(dsb_world* world, double max_linear_speed, double max_angular_speed, int32_t* bad_body);

/* PyBullet's resetBasePositionAndOrientation: pose and zero velocities. */
dsb_status dsb_world_reset_pose(dsb_world* world, int32_t id, const dsb_pose* pose);
/* PyBullet's resetBaseVelocity. */
dsb_status dsb_world_set_velocity(dsb_world* world, int32_t id, const double linear[3], const double angular[3]);
dsb_status dsb_world_get_state(const dsb_world* world, int32_t id, dsb_state* out);
/* Number of points in every contact manifold touching the body. */
dsb_status dsb_world_contact_count(const dsb_world* world, int32_t id, int32_t* out);
/* Copies up to cap points; *n_total receives the full count. */
dsb_status dsb_world_contacts(const dsb_world* world, int32_t id, dsb_contact* buf, size_t cap, size_t* n_total);
/* Largest linear speed of any dynamic body, m/s (0 when there is none). */
dsb_status dsb_world_max_linear_speed(const dsb_world* world, double* out);
/* Mass (kg) and diagonal of the local inertia (kg m^2) Bullet uses. */
dsb_status dsb_world_mass_properties(const dsb_world* world, int32_t id, double* mass, double inertia[3]);
/* Number of body slots (ground included, removed bodies included). */
dsb_status dsb_world_slot_count(const dsb_world* world, int32_t* out);

#ifdef __cplusplus
}
#endif

#endif
