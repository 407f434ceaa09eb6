#define _POSIX_C_SOURCE 200809L
/* The C API's last gaps and the pile: handles that carry their generation
 * (a freed handle stays refused when its address is reused), a list of rocks
 * with a freed one, sub-pixel goals, a stone given in millimetres as metres,
 * a ground read from a scan file, and drystack_scene_plan_pile. The scans'
 * folder is the first argument; "quick" as the second: fewer, cheaper plans
 * (the valgrind pass). */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <unistd.h>

static const double BOX_V[8 * 3] = {
    0.00, 0.00, 0.00, 0.08, 0.00, 0.00, 0.00, 0.05, 0.00, 0.08, 0.05, 0.00,
    0.00, 0.00, 0.03, 0.08, 0.00, 0.03, 0.00, 0.05, 0.03, 0.08, 0.05, 0.03,
};
static const uint32_t BOX_T[12 * 3] = {
    0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5,
};

/* A handle freed and then used again is refused, however often the
 * allocator hands its memory to new objects of the same type. */
static void test_generations(void) {
    drystack_rock* old = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(BOX_V, 8, BOX_T, 12, 2500.0, 0.6, &old), DRYSTACK_OK);
    drystack_rock_free(old);
    for (int k = 0; k < 50; ++k) {
        drystack_rock* fresh = NULL;
        CHECK_STATUS(drystack_rock_from_mesh(BOX_V, 8, BOX_T, 12, 2500.0, 0.6, &fresh), DRYSTACK_OK);
        CHECK(fresh != old);
        size_t nv = 0, nt = 0;
        CHECK_STATUS(drystack_rock_counts(old, &nv, &nt), DRYSTACK_ERR_HANDLE);
        CHECK_STATUS(drystack_rock_counts(fresh, &nv, &nt), DRYSTACK_OK);
        drystack_rock_free(fresh);
        /* A second free of a freed handle does nothing. */
        drystack_rock_free(fresh);
    }
    CHECK(strstr(drystack_last_error(), "not a live drystack_rock") != NULL);

    /* An environment over rocks with a freed, a foreign or a NULL one. */
    drystack_rock *a = NULL, *b = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(BOX_V, 8, BOX_T, 12, 2500.0, 0.6, &a), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_from_mesh(BOX_V, 8, BOX_T, 12, 2500.0, 0.6, &b), DRYSTACK_OK);
    drystack_rock_free(b);
    const drystack_rock* list[2] = {a, b};
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new_from_rocks(NULL, list, 2, &env), DRYSTACK_ERR_HANDLE);
    CHECK(strstr(drystack_last_error(), "rocks[1]") != NULL && env == NULL);
    double foreign[8] = {0};
    list[1] = (const drystack_rock*)foreign;
    CHECK_STATUS(drystack_env_new_from_rocks(NULL, list, 2, &env), DRYSTACK_ERR_HANDLE);
    list[1] = NULL;
    CHECK_STATUS(drystack_env_new_from_rocks(NULL, list, 2, &env), DRYSTACK_ERR_NULL_POINTER);
    CHECK(strstr(drystack_last_error(), "rocks[1]") != NULL);
    list[1] = a;
    CHECK_STATUS(drystack_env_new_from_rocks(NULL, list, 2, &env), DRYSTACK_OK);
    /* A handle of another type is refused as such. */
    size_t nv = 0, nt = 0;
    CHECK_STATUS(drystack_rock_counts((const drystack_rock*)env, &nv, &nt), DRYSTACK_ERR_HANDLE);
    CHECK(strstr(drystack_last_error(), "is a drystack_env, not a drystack_rock") != NULL);
    drystack_env_free(env);
    drystack_rock_free(a);
}

/* A stone whose millimetre coordinates were given as metres is refused and named. */
static void test_mesh_size(void) {
    double big[8 * 3];
    for (int k = 0; k < 24; ++k) big[k] = BOX_V[k] * 1000.0;
    drystack_rock* r = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(big, 8, BOX_T, 12, 2500.0, 0.6, &r), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "80 m across") != NULL);
    CHECK(r == NULL);
    double tiny[8 * 3];
    for (int k = 0; k < 24; ++k) tiny[k] = BOX_V[k] / 1000.0;
    CHECK_STATUS(drystack_rock_from_mesh(tiny, 8, BOX_T, 12, 2500.0, 0.6, &r), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "1 cm to 5 m") != NULL);
}

/* Goals under a pixel wide are refused before rounding, and the goal stays. */
static void test_goal(void) {
    drystack_scene* s = NULL;
    CHECK_STATUS(drystack_scene_new(NULL, &s), DRYSTACK_OK);
    const double p = 1.0 / 256.0;
    CHECK_STATUS(drystack_scene_set_goal(s, 0.1, 0.1, 0.1 + 0.6 * p, 0.3), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_goal(s, 0.1, 0.1, 0.3, 0.1 + 0.9 * p), DRYSTACK_ERR_INVALID_ARGUMENT);
    double iou = 0.0;
    CHECK_STATUS(drystack_scene_iou(s, &iou), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_scene_set_goal(s, 0.1, 0.1, 0.1 + p, 0.1 + p), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_set_goal(s, 0.1, 0.1, 0.3, NAN), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_scene_free(s);
    CHECK_STATUS(drystack_scene_set_goal(s, 0.1, 0.1, 0.3, 0.3), DRYSTACK_ERR_HANDLE);
}

/* A ground read from a scan file: laid as the command line lays it. */
static void test_ground_file(const char* dir) {
    char path[1024];
    snprintf(path, sizeof path, "%s/landscape_a.ply", dir);
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    double b[6] = {0};
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "auto", 0.0, 1, b), DRYSTACK_OK);
    CHECK(fabs(b[0]) < 1e-12 && fabs(b[1]) < 1e-12 && fabs(b[2]) < 1e-12);
    CHECK(fabs(b[3] - 1.652) < 1e-3 && fabs(b[4] - 0.723) < 1e-3 && fabs(b[5] - 0.457) < 1e-3);
    /* In the file's frame: the sensor looked down from about 2 m. */
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", 0.0, 0, b), DRYSTACK_OK);
    CHECK(b[2] < -1.5 && b[5] < -1.0);
    /* As a point cloud of its vertices at 20 mm cells. */
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, NULL, 0.02, 1, NULL), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "furlong", 0.0, 1, b), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "furlong") != NULL);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", -1.0, 1, b), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", NAN, 1, b), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", 0.0, 2, b), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, "/nonexistent/site.ply", "m", 0.0, 1, b), DRYSTACK_ERR_IO);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, NULL, "m", 0.0, 1, b), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_config_set_ground_file(NULL, path, "m", 0.0, 1, b), DRYSTACK_ERR_NULL_POINTER);
    snprintf(path, sizeof path, "/tmp/drystack-test-pile-%ld.ply", (long)getpid());
    FILE* f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
        fputs("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1 2\n", f);
        fclose(f);
        CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", 0.0, 1, b), DRYSTACK_ERR_PARSE);
        remove(path);
    }
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_config_set_ground_file(cfg, path, "m", 0.0, 1, b), DRYSTACK_ERR_HANDLE);
}

/* A pile on flat ground: each stone once, refusals first. */
static void test_plan_pile(const char* dir, int quick) {
    const char* names[3] = {"stone_0.ply", "stone_E34_mm.ply", "slab_A0_mm.ply"};
    drystack_rock* pile[3];
    for (int k = 0; k < 3; ++k) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        CHECK_STATUS(drystack_rock_from_file(path, "auto", 2700.0, 0.6, &pile[k]), DRYSTACK_OK);
    }
    double pixel = 0.0, max_z = 0.0;
    size_t rows = 0, cols = 0;
    CHECK_STATUS(drystack_site_for_stones(1.6, 0.8, 0.5, 32, &pixel, &rows, &cols, &max_z), DRYSTACK_OK);
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_site(cfg, pixel, rows, cols, 32, 0.25 + 0.5), DRYSTACK_OK);
    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(cfg, &scene), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    drystack_planner_config* pc = NULL;
    CHECK_STATUS(drystack_planner_config_new(&pc), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(pc, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(pc, quick ? 1 : 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_physics(pc, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);
    const drystack_rock* left[3] = {pile[0], pile[1], pile[2]};
    drystack_placement pl;
    uint32_t face = 99;
    drystack_pose source;
    CHECK_STATUS(drystack_scene_plan_pile(scene, left, 3, 2, 2, pc, &pl, &face, &source), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_scene_set_goal(scene, 0.5, 0.32, 1.1, 0.48), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan_pile(scene, left, 0, 2, 2, pc, &pl, &face, &source), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_plan_pile(scene, left, 3, 0, 2, pc, &pl, &face, &source), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_plan_pile(scene, NULL, 3, 2, 2, pc, &pl, &face, &source), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_plan_pile(scene, left, 3, 2, 2, pc, NULL, &face, &source), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_plan_pile(NULL, left, 3, 2, 2, pc, &pl, &face, &source), DRYSTACK_ERR_NULL_POINTER);
    drystack_planner_config* choose = NULL;
    CHECK_STATUS(drystack_planner_config_new(&choose), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_choose_rock(choose, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan_pile(scene, left, 3, 2, 2, choose, &pl, &face, &source),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_planner_config_free(choose);

    int taken[3] = {0, 0, 0}, n_left = 3, order[3];
    int index[3] = {0, 1, 2};
    for (int step = 0; step < 3; ++step) {
        face = 99;
        const drystack_status st =
            drystack_scene_plan_pile(scene, left, (size_t)n_left, 2, quick ? 1 : 2, pc, &pl, &face, &source);
        CHECK_STATUS(st, DRYSTACK_OK);
        CHECK(pl.rock < (uint32_t)n_left && face < 2);
        if (st != DRYSTACK_OK || pl.rock >= (uint32_t)n_left) break;
        const int k = index[pl.rock];
        order[step] = k;
        /* The answer's scan pose is the chosen stone's source pose of its placing pose. */
        drystack_pose again;
        CHECK_STATUS(drystack_rock_source_pose(pile[k], &pl.pose, &again), DRYSTACK_OK);
        CHECK(memcmp(&again.position, &source.position, sizeof source.position) == 0);
        drystack_pose rest;
        CHECK_STATUS(drystack_scene_settle_rock(scene, pile[k], &pl.pose, &rest), DRYSTACK_OK);
        taken[k] += 1;
        left[pl.rock] = left[n_left - 1];
        index[pl.rock] = index[n_left - 1];
        n_left -= 1;
    }
    CHECK(taken[0] == 1 && taken[1] == 1 && taken[2] == 1);
    double iou = 0.0;
    CHECK_STATUS(drystack_scene_iou(scene, &iou), DRYSTACK_OK);
    CHECK(iou > 0.0);
    printf("pile order %d %d %d, IoU %.4f\n", order[0], order[1], order[2], iou);
    /* A freed stone in the pile is a bad handle, named by its place. */
    drystack_rock_free(pile[2]);
    const drystack_rock* again[2] = {pile[0], pile[2]};
    CHECK_STATUS(drystack_scene_plan_pile(scene, again, 2, 1, 1, pc, &pl, NULL, NULL), DRYSTACK_ERR_HANDLE);
    CHECK(strstr(drystack_last_error(), "rocks[1]") != NULL);
    drystack_rock_free(pile[0]);
    drystack_rock_free(pile[1]);
    drystack_planner_config_free(pc);
    drystack_scene_free(scene);
}

int main(int argc, char** argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s SCANS_DIR [quick]\n", argv[0]);
        return 2;
    }
    const int quick = argc > 2 && strcmp(argv[2], "quick") == 0;
    test_generations();
    test_mesh_size();
    test_goal();
    test_ground_file(argv[1]);
    test_plan_pile(argv[1], quick);
    return finish("test_pile");
}
