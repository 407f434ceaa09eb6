/* A wall of real scans through the C ABI: each stone of
 * ../shared/fixtures/scanned/ read from its own file in its own units and
 * frame, on a 1.7 × 0.8 m site of their scale; the planner chooses each
 * stone's face and yaw, the stone is placed by simulation and the scene
 * holds it at rest; a second scene takes every stone at those resting poses.
 * Checks the answers' sense (on the site, above the ground, the fill
 * growing, the scan's pose consistent) and the refusals.
 * Usage: test_wall SCANNED_DIR [quick] ("quick": two stones, cheaper plans,
 * for the valgrind pass). */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <stdlib.h>

static const double W = 1.7, D = 0.8;

struct stone {
    const char* file;
    const char* units;
};

static int finite_pose(const drystack_pose* p) {
    for (int k = 0; k < 3; ++k)
        if (!isfinite(p->position[k])) return 0;
    double n = 0.0;
    for (int k = 0; k < 4; ++k) n += p->orientation_xyzw[k] * p->orientation_xyzw[k];
    return fabs(n - 1.0) < 1e-9;
}

int main(int argc, char** argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s SCANNED_DIR [quick]\n", argv[0]);
        return 2;
    }
    const int quick = argc > 2 && strcmp(argv[2], "quick") == 0;
    const struct stone all[4] = {
        {"stone_0.ply", "m"},
        {"stone_E34_mm.ply", "mm"},
        {"stone_AAA.ply", "auto"},
        {"slab_A0_mm.ply", "mm"},
    };
    const int n = quick ? 2 : 4;
    drystack_rock* rocks[4] = {NULL};
    char path[4096];
    for (int k = 0; k < n; ++k) {
        snprintf(path, sizeof path, "%s/%s", argv[1], all[k].file);
        CHECK_STATUS(drystack_rock_from_file(path, all[k].units, 2700.0, 0.6, &rocks[k]), DRYSTACK_OK);
    }
    /* The open scan is refused, naming its bad edges. */
    drystack_rock* open = NULL;
    snprintf(path, sizeof path, "%s/stone_A13_mm_open.ply", argv[1]);
    CHECK_STATUS(drystack_rock_from_file(path, "mm", 2700.0, 0.6, &open), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(open == NULL);

    /* A site of the stones' scale: stones up to 0.65 m across at any face. */
    double pixel = 0.0, max_z = 0.0;
    size_t rows = 0, cols = 0;
    CHECK_STATUS(drystack_site_for_stones(W, D, 0.65, 32, &pixel, &rows, &cols, &max_z), DRYSTACK_OK);
    CHECK(fabs(pixel - 0.65 / 32) < 1e-15 && rows == 84 && cols == 40);
    CHECK_STATUS(drystack_site_for_stones(0.3, D, 0.65, 32, &pixel, &rows, &cols, &max_z),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_site_for_stones(W, D, 0.65, 32, &pixel, &rows, &cols, &max_z), DRYSTACK_OK);
    max_z = 0.25 + 0.65; /* a 0.25 m high wall */
    drystack_env_config* config = NULL;
    CHECK_STATUS(drystack_env_config_new(&config), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_site(config, pixel, rows, cols, 0, max_z), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_site(config, NAN, rows, cols, 32, max_z), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_site(config, pixel, rows, cols, 32, max_z), DRYSTACK_OK);

    /* An environment at that site says so, and its dims answer for a site that is not square. */
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(config, &env), DRYSTACK_OK);
    size_t r = 0, c = 0, o = 0, side = 0, n_actions = 0;
    double p = 0.0, z = 0.0;
    CHECK_STATUS(drystack_env_site(env, &p, &r, &c, &o, &z), DRYSTACK_OK);
    CHECK(p == pixel && r == rows && c == cols && o == 32 && z == max_z);
    CHECK_STATUS(drystack_env_dims(env, &side, &o, &n_actions), DRYSTACK_OK);
    CHECK(side == rows && o == 32 && n_actions == (rows - 32 + 1) * (cols - 32 + 1));
    drystack_env_free(env);

    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(config, &scene), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_site(scene, &p, &r, &c, NULL, NULL), DRYSTACK_OK);
    CHECK(p == pixel && r == rows && c == cols);
    drystack_planner_config* pc = NULL;
    CHECK_STATUS(drystack_planner_config_new(&pc), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(pc, quick ? 1 : 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(pc, quick ? 1 : 2), DRYSTACK_OK);
    const uint32_t faces = quick ? 1 : 2;
    drystack_placement pl;
    uint32_t face = 99;
    drystack_pose source;
    double iou = -1.0;
    CHECK_STATUS(drystack_scene_plan_faces(scene, rocks[0], faces, pc, &pl, &face, &source), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_scene_iou(scene, &iou), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_scene_set_goal(scene, 0.085, 0.2, 1.615, 0.6), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan_faces(scene, rocks[0], 0, pc, &pl, &face, &source),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_plan_faces(scene, NULL, faces, pc, &pl, &face, &source), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_plan_faces(scene, rocks[0], faces, pc, NULL, &face, &source), DRYSTACK_ERR_NULL_POINTER);

    drystack_pose rest[4];
    double last_iou = 0.0;
    for (int k = 0; k < n; ++k) {
        face = 99;
        CHECK_STATUS(drystack_scene_plan_faces(scene, rocks[k], faces, pc, &pl, &face, &source), DRYSTACK_OK);
        CHECK(face < faces);
        CHECK(pl.proposals >= 1 && pl.proposals <= faces * 4);
        CHECK(finite_pose(&pl.pose) && finite_pose(&source));
        CHECK(pl.pose.position[0] > 0.0 && pl.pose.position[0] < W && pl.pose.position[1] > 0.0 &&
              pl.pose.position[1] < D);
        /* The answer's scan pose is the rock's source pose of its placing pose. */
        drystack_pose again;
        CHECK_STATUS(drystack_rock_source_pose(rocks[k], &pl.pose, &again), DRYSTACK_OK);
        CHECK(memcmp(&again.position, &source.position, sizeof source.position) == 0);
        /* Placed by simulation: the scene holds it at rest. */
        CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[k], &pl.pose, &rest[k]), DRYSTACK_OK);
        CHECK(finite_pose(&rest[k]) && rest[k].position[2] > 0.0 && rest[k].position[2] < 0.5);
        uint32_t count = 0;
        CHECK_STATUS(drystack_scene_rock_count(scene, &count), DRYSTACK_OK);
        CHECK(count == (uint32_t)(k + 1));
        CHECK_STATUS(drystack_scene_iou(scene, &iou), DRYSTACK_OK);
        CHECK(iou >= 0.0 && iou <= 1.0);
        last_iou = iou;
        printf("%s: face %u, yaw %.3f rad, rests at (%.3f, %.3f, %.3f) m, IoU %.4f\n", all[k].file, face, pl.yaw,
               rest[k].position[0], rest[k].position[1], rest[k].position[2], iou);
    }
    CHECK(last_iou > 0.0);
    /* The stones as the scene holds them now (settling may move earlier ones). */
    for (int k = 0; k < n; ++k) CHECK_STATUS(drystack_scene_rock_pose(scene, (uint32_t)k, &rest[k]), DRYSTACK_OK);

    /* A second scene takes each stone at its resting pose, as a robot adds what it measured. */
    drystack_scene* measured = NULL;
    CHECK_STATUS(drystack_scene_new(config, &measured), DRYSTACK_OK);
    for (int k = 0; k < n; ++k) CHECK_STATUS(drystack_scene_add_rock(measured, rocks[k], &rest[k]), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_set_goal(measured, 0.085, 0.2, 1.615, 0.6), DRYSTACK_OK);
    double iou2 = -1.0;
    CHECK_STATUS(drystack_scene_iou(measured, &iou2), DRYSTACK_OK);
    CHECK(iou2 == last_iou);
    /* A stone inside another is refused there. */
    CHECK_STATUS(drystack_scene_add_rock(measured, rocks[0], &rest[0]), DRYSTACK_ERR_INVALID_ARGUMENT);

    /* A scanned ground from C: a 0.3 m platform 50 mm high; a stone released
     * over it rests on it, higher than on the flat ground. */
    {
        const double v[12] = {0.5, 0.2, 0.05, 0.8, 0.2, 0.05, 0.8, 0.5, 0.05, 0.5, 0.5, 0.05};
        const uint32_t t[6] = {0, 1, 2, 0, 2, 3};
        const uint32_t bad[6] = {0, 1, 2, 0, 2, 4};
        const double nan_v[12] = {0.5, 0.2, NAN, 0.8, 0.2, 0.05, 0.8, 0.5, 0.05, 0.5, 0.5, 0.05};
        CHECK_STATUS(drystack_env_config_set_ground(config, v, 4, bad, 2), DRYSTACK_ERR_INVALID_ARGUMENT);
        CHECK_STATUS(drystack_env_config_set_ground(config, nan_v, 4, t, 2), DRYSTACK_ERR_INVALID_ARGUMENT);
        CHECK_STATUS(drystack_env_config_set_ground(config, NULL, 4, t, 2), DRYSTACK_ERR_NULL_POINTER);
        CHECK_STATUS(drystack_env_config_set_ground(config, v, 4, t, 2), DRYSTACK_OK);
        drystack_scene* raised = NULL;
        CHECK_STATUS(drystack_scene_new(config, &raised), DRYSTACK_OK);
        drystack_pose release = {{0.65, 0.35, 0.5}, {0.0, 0.0, 0.0, 1.0}}, on_ground;
        CHECK_STATUS(drystack_scene_settle_rock(raised, rocks[0], &release, &on_ground), DRYSTACK_OK);
        CHECK(on_ground.position[2] > 0.05 + 0.03);
        drystack_scene_free(raised);
        CHECK_STATUS(drystack_env_config_set_ground(config, NULL, 0, NULL, 0), DRYSTACK_OK);
        drystack_scene* flat = NULL;
        CHECK_STATUS(drystack_scene_new(config, &flat), DRYSTACK_OK);
        drystack_pose on_flat;
        CHECK_STATUS(drystack_scene_settle_rock(flat, rocks[0], &release, &on_flat), DRYSTACK_OK);
        CHECK(on_flat.position[2] < on_ground.position[2] - 0.04);
        printf("stone_0 released over a 50 mm platform rests at z = %.3f m, on the flat ground at %.3f m\n",
               on_ground.position[2], on_flat.position[2]);
        drystack_scene_free(flat);

        /* The same platform seen as a point cloud (a 5 mm grid of points on
         * it and on the flat ground around it): the stone rests as high. */
        enum { SIDE = 121 };
        double* cloud = malloc(sizeof(double) * 3 * SIDE * SIDE);
        CHECK(cloud != NULL);
        for (int i = 0; i < SIDE; ++i) {
            for (int j = 0; j < SIDE; ++j) {
                double x = 0.35 + 0.005 * i, y = 0.05 + 0.005 * j;
                int on = x >= 0.5 && x <= 0.8 && y >= 0.2 && y <= 0.5;
                double* p = cloud + 3 * (i * SIDE + j);
                p[0] = x;
                p[1] = y;
                p[2] = on ? 0.05 : 0.0;
            }
        }
        CHECK_STATUS(drystack_env_config_set_ground_points(config, cloud, SIDE * SIDE, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
        CHECK_STATUS(drystack_env_config_set_ground_points(config, NULL, 10, 0.01), DRYSTACK_ERR_NULL_POINTER);
        cloud[5] = NAN;
        CHECK_STATUS(drystack_env_config_set_ground_points(config, cloud, SIDE * SIDE, 0.01), DRYSTACK_ERR_INVALID_ARGUMENT);
        cloud[5] = 0.0;
        CHECK_STATUS(drystack_env_config_set_ground_points(config, cloud, SIDE * SIDE, 0.01), DRYSTACK_OK);
        drystack_scene* seen = NULL;
        CHECK_STATUS(drystack_scene_new(config, &seen), DRYSTACK_OK);
        drystack_pose on_cloud;
        CHECK_STATUS(drystack_scene_settle_rock(seen, rocks[0], &release, &on_cloud), DRYSTACK_OK);
        CHECK(fabs(on_cloud.position[2] - on_ground.position[2]) < 0.01);
        printf("on the platform seen as a cloud of %d points it rests at z = %.3f m\n", SIDE * SIDE,
               on_cloud.position[2]);
        drystack_scene_free(seen);
        CHECK_STATUS(drystack_env_config_set_ground_points(config, NULL, 0, 0.01), DRYSTACK_OK);
        free(cloud);
    }

    drystack_scene_free(measured);
    drystack_scene_free(scene);
    drystack_planner_config_free(pc);
    drystack_env_config_free(config);
    for (int k = 0; k < n; ++k) drystack_rock_free(rocks[k]);
    return finish("test_wall");
}
