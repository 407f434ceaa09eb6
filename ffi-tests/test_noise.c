/* A robot's placement error through the C ABI: the environment's model
 * (refusals by value, the executed error of each step, the same seed the
 * same noisy episode), the robust planner's settings and their refusals,
 * and the loop a robot runs in its own scene: plan for the error, place
 * with it, correct the placed rock's pose to the measured one. "quick" as
 * the first argument: fewer, cheaper plans (the valgrind pass). */
#include "drystack.h"
#include "check.h"

#include <math.h>

static const double DEG = 3.14159265358979323846 / 180.0;

/* Runs 3 steps of an episode of seed `seed` under 8 mm / 3° and fills the
 * executed errors and the last step's result. */
static void noisy_episode(uint64_t seed, drystack_placement_error errors[3], drystack_step_result* last) {
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 3), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_physics(cfg, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_placement_noise(cfg, 0.008, 3 * DEG, 1 * DEG), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_reset(env, seed), DRYSTACK_OK);
    drystack_placement_error none;
    CHECK_STATUS(drystack_env_last_placement_error(env, &none), DRYSTACK_OK);
    CHECK(none.exact == 1 && none.dx == 0.0);
    for (int t = 0; t < 3; ++t) {
        CHECK_STATUS(drystack_env_step_yaw(env, 40 * 97 + 40 + 6 * t, 0.3, last), DRYSTACK_OK);
        CHECK_STATUS(drystack_env_last_placement_error(env, &errors[t]), DRYSTACK_OK);
        CHECK(errors[t].exact == 0);
        CHECK(fabs(errors[t].dx) < 0.05 && fabs(errors[t].dyaw) < 20 * DEG);
    }
    CHECK_STATUS(drystack_env_last_placement_error(env, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_last_placement_error(NULL, &none), DRYSTACK_ERR_NULL_POINTER);
    drystack_env_free(env);
}

int main(int argc, char** argv) {
    const int quick = argc > 1 && strcmp(argv[1], "quick") == 0;

    /* The environment's model: bad values are refused, naming the value. */
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_placement_noise(cfg, NAN, 0.0, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "NaN") != NULL);
    CHECK_STATUS(drystack_env_config_set_placement_noise(cfg, 0.0, -0.01, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "-0.01") != NULL);
    CHECK_STATUS(drystack_env_config_set_placement_noise(cfg, 0.06, 0.0, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "tenth of the site") != NULL);
    CHECK_STATUS(drystack_env_config_set_placement_noise(cfg, 0.0, 0.0, 50 * DEG), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "tilt") != NULL && strstr(drystack_last_error(), "45") != NULL);
    CHECK_STATUS(drystack_env_config_set_placement_noise(NULL, 0.0, 0.0, 0.0), DRYSTACK_ERR_NULL_POINTER);
    drystack_env_config_free(cfg);

    /* The same seed repeats the same noisy episode, bit for bit; another seed errs otherwise. */
    drystack_placement_error a[3], b[3], c[3];
    drystack_step_result ra, rb, rc;
    noisy_episode(5, a, &ra);
    noisy_episode(5, b, &rb);
    noisy_episode(6, c, &rc);
    for (int t = 0; t < 3; ++t)
        CHECK(a[t].dx == b[t].dx && a[t].dy == b[t].dy && a[t].dyaw == b[t].dyaw && a[t].tilt == b[t].tilt &&
              a[t].tilt_axis == b[t].tilt_axis);
    CHECK(ra.iou == rb.iou && ra.ad == rb.ad && memcmp(&ra.placing_pose, &rb.placing_pose, sizeof ra.placing_pose) == 0);
    CHECK(a[0].dx != c[0].dx);

    /* An exact environment reports exact placing. */
    drystack_env* exact = NULL;
    CHECK_STATUS(drystack_env_new(NULL, &exact), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(exact, 1), DRYSTACK_OK);
    drystack_step_result r;
    CHECK_STATUS(drystack_env_step(exact, 48 * 97 + 48, &r), DRYSTACK_OK);
    drystack_placement_error e;
    CHECK_STATUS(drystack_env_last_placement_error(exact, &e), DRYSTACK_OK);
    CHECK(e.exact == 1 && e.dx == 0.0 && e.tilt == 0.0);
    drystack_env_free(exact);

    /* The robust planner's settings and their refusals. */
    drystack_planner_config* pc = NULL;
    CHECK_STATUS(drystack_planner_config_new_preset("lookahead-robust", &pc), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_robust(pc, 65, 0.5), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_robust(pc, 4, NAN), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_screening(pc, 2, 0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_physics(pc, 7), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_noise(pc, -0.001, 0.0, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_robust(NULL, 4, 0.5), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_planner_config_set_candidates(pc, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(pc, quick ? 1 : 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_robust(pc, 3, 0.5), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_screening(pc, 0, 0), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_physics(pc, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);

    /* A scene whose robot errs by 8 mm / 3°: the planner samples that model. */
    drystack_env_config* sc = NULL;
    CHECK_STATUS(drystack_env_config_new(&sc), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_placement_noise(sc, 0.008, 3 * DEG, 0.0), DRYSTACK_OK);
    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(sc, &scene), DRYSTACK_OK);
    drystack_env_config_free(sc);
    CHECK_STATUS(drystack_scene_set_goal(scene, 0.15, 0.10, 0.30, 0.35), DRYSTACK_OK);
    drystack_spread spread;
    CHECK_STATUS(drystack_scene_last_spread(scene, &spread), DRYSTACK_ERR_STATE);
    drystack_rock* rocks[2] = {NULL, NULL};
    CHECK_STATUS(drystack_rock_standard(5001, &rocks[0]), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_standard(5002, &rocks[1]), DRYSTACK_OK);
    drystack_placement pl;
    for (int k = 0; k < 2; ++k) {
        const drystack_rock* hand[1] = {rocks[k]};
        CHECK_STATUS(drystack_scene_plan(scene, hand, 1, pc, &pl), DRYSTACK_OK);
        CHECK_STATUS(drystack_scene_last_spread(scene, &spread), DRYSTACK_OK);
        CHECK(spread.samples == 3 && spread.std >= 0.0);
        CHECK(fabs(pl.score - (spread.mean - 0.5 * spread.std)) < 1e-12);
        /* The robot misses by 5 mm in x and places; the controller measures the rest. */
        drystack_pose release = pl.pose, rest;
        release.position[0] += 0.005;
        release.position[2] += 0.003;
        CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[k], &release, &rest), DRYSTACK_OK);
        drystack_pose measured = rest;
        measured.position[1] += 0.001; /* its scanner's own error */
        CHECK_STATUS(drystack_scene_set_rock_pose(scene, (uint32_t)k, &measured), DRYSTACK_OK);
        drystack_pose back;
        CHECK_STATUS(drystack_scene_rock_pose(scene, (uint32_t)k, &back), DRYSTACK_OK);
        CHECK(memcmp(back.position, measured.position, sizeof back.position) == 0);
    }
    /* Corrections that cannot be are refused and change nothing. */
    drystack_pose keep, moved;
    CHECK_STATUS(drystack_scene_rock_pose(scene, 1, &keep), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_rock_pose(scene, 0, &moved), DRYSTACK_OK);
    moved.position[2] += 0.02; /* clear of the ground, into rock 0 */
    CHECK_STATUS(drystack_scene_set_rock_pose(scene, 1, &moved), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "inside rock 0") != NULL);
    CHECK_STATUS(drystack_scene_set_rock_pose(scene, 2, &moved), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK_STATUS(drystack_scene_set_rock_pose(scene, 1, NULL), DRYSTACK_ERR_NULL_POINTER);
    moved.orientation_xyzw[3] = 0.5;
    CHECK_STATUS(drystack_scene_set_rock_pose(scene, 0, &moved), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_pose after;
    CHECK_STATUS(drystack_scene_rock_pose(scene, 1, &after), DRYSTACK_OK);
    CHECK(memcmp(&after, &keep, sizeof after) == 0);
    CHECK_STATUS(drystack_scene_last_spread(scene, NULL), DRYSTACK_ERR_NULL_POINTER);

    /* An exact plan reports no samples: the score alone. */
    drystack_planner_config* plain = NULL;
    CHECK_STATUS(drystack_planner_config_new(&plain), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(plain, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(plain, 1), DRYSTACK_OK);
    const drystack_rock* hand[1] = {rocks[0]};
    CHECK_STATUS(drystack_scene_plan(scene, hand, 1, plain, &pl), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_last_spread(scene, &spread), DRYSTACK_OK);
    CHECK(spread.samples == 0 && spread.std == 0.0 && spread.mean == pl.score);
    printf("noise: robust plans of 3 samples, the scene corrected to its measured poses\n");

    drystack_planner_config_free(plain);
    drystack_planner_config_free(pc);
    drystack_scene_free(scene);
    drystack_rock_free(rocks[0]);
    drystack_rock_free(rocks[1]);
    return finish("test_noise");
}
