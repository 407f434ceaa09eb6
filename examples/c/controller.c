/* A robot controller's loop with drystack, in C. The simulator stands in
 * for the world: each step the controller sees the structure as a depth
 * camera's point cloud and the rock in its gripper as a scanned mesh, turns
 * them into maps, plans the placement with a policy, and places the rock.
 *
 *   cc -std=c11 -I include examples/c/controller.c -L target/release -ldrystack \
 *      -Wl,-rpath,target/release -lm -o controller && ./controller [policy] [rocks]
 *
 * (or, after `make install`: cc examples/c/controller.c $(pkg-config --cflags --libs drystack))
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "drystack.h"

#define SIDE 128
#define OBJ 32

static int fail(const char* what, drystack_status st) {
    fprintf(stderr, "%s failed: %s: %s\n", what, drystack_status_str(st), drystack_last_error());
    return 1;
}

#define TRY(what, call)                    \
    do {                                   \
        drystack_status st_ = (call);      \
        if (st_ != DRYSTACK_OK) return fail(what, st_); \
    } while (0)

int main(int argc, char** argv) {
    const char* policy_name = argc > 1 ? argv[1] : "learned";
    unsigned rocks = argc > 2 ? (unsigned)atoi(argv[2]) : 10;
    const double pixel = 1.0 / 256.0; /* m: the thesis's camera */
    static float camera[SIDE * SIDE], goal[SIDE * SIDE], unused[OBJ * OBJ];
    static float overhead[SIDE * SIDE], object[OBJ * OBJ];
    static double cloud[SIDE * SIDE * 3];

    drystack_env_config* cfg = NULL;
    TRY("config", drystack_env_config_new(&cfg));
    TRY("config", drystack_env_config_set_episode_length(cfg, rocks));
    drystack_env* world = NULL;
    TRY("environment", drystack_env_new(cfg, &world));
    drystack_env_config_free(cfg); /* the environment keeps a copy */
    TRY("reset", drystack_env_reset(world, 1));
    drystack_policy* policy = NULL;
    TRY("policy", drystack_policy_new(policy_name, 1, &policy));
    printf("drystack %s controller: %u rocks, policy %s\n", drystack_version(), rocks, policy_name);
    printf("%3s %8s %28s %8s %8s\n", "t", "action", "placing pose x, y, z (m)", "IoU_t", "AD_t");

    for (unsigned t = 1; t <= rocks; ++t) {
        /* The camera: one point per pixel of the structure's depth image. */
        TRY("camera", drystack_env_maps(world, camera, SIDE * SIDE, goal, SIDE * SIDE, unused, OBJ * OBJ));
        size_t n = 0;
        for (int i = 0; i < SIDE; ++i)
            for (int j = 0; j < SIDE; ++j) {
                cloud[3 * n] = (i + 1) * pixel; /* where the camera samples pixel (i, j) */
                cloud[3 * n + 1] = j * pixel;
                cloud[3 * n + 2] = camera[i * SIDE + j];
                ++n;
            }
        TRY("elevation map", drystack_elevation_map(cloud, n, 0.5 * pixel, -0.5 * pixel, pixel, SIDE, SIDE,
                                                    DRYSTACK_EMPTY_FILL_LOWEST, overhead, SIDE * SIDE));
        /* The scanner: the rock in the gripper as a mesh. */
        drystack_rock* rock = NULL;
        TRY("next rock", drystack_env_next_rock(world, &rock));
        size_t nv = 0, nt = 0;
        TRY("rock size", drystack_rock_counts(rock, &nv, &nt));
        double* v = malloc(3 * nv * sizeof *v);
        uint32_t* tri = malloc(3 * nt * sizeof *tri);
        if (!v || !tri) return 1;
        TRY("rock mesh", drystack_rock_mesh(rock, v, 3 * nv, tri, 3 * nt));
        TRY("object map", drystack_object_map(v, nv, tri, nt, 0.0, pixel, OBJ, object, OBJ * OBJ));
        free(v);
        free(tri);
        drystack_rock_free(rock);
        /* Plan, then place. */
        drystack_pose pose;
        uint32_t action = 0;
        TRY("propose", drystack_policy_propose_yaw(policy, overhead, SIDE, SIDE, goal, object, OBJ, pixel, &pose, &action));
        drystack_step_result r;
        /* The pose carries the policy's yaw (the learned network turns rocks). */
        const double yaw = 2.0 * atan2(pose.orientation_xyzw[2], pose.orientation_xyzw[3]);
        TRY("place", drystack_env_step_yaw(world, action, yaw, &r));
        printf("%3u %8u (%8.4f, %8.4f, %8.4f) %8.4f %8.4f\n", t, action, pose.position[0], pose.position[1],
               pose.position[2], r.iou, r.ad);
        if (r.terminated || r.truncated) break;
    }
    drystack_policy_free(policy);
    drystack_env_free(world);
    return 0;
}
