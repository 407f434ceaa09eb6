/* The environment through the C ABI: a full episode, every error status,
 * the vectorised step, and two threads with their own environments. */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <pthread.h>

static void test_episode(void) {
    drystack_env_config cfg;
    CHECK_STATUS(drystack_env_config_default(&cfg), DRYSTACK_OK);
    CHECK(cfg.episode_length == 30 && cfg.time_step == 0.01 && cfg.goal_ratio == 0.25);
    /* The enums the config names are in the header. */
    CHECK(cfg.reward_metric == DRYSTACK_METRIC_IOU && cfg.rocks == DRYSTACK_ROCKS_STANDARD_TEST);
    cfg.episode_length = 3;
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_OK);

    size_t side = 0, oside = 0, nact = 0;
    CHECK_STATUS(drystack_env_dims(env, &side, &oside, &nact), DRYSTACK_OK);
    CHECK(side == 128 && oside == 32 && nact == 9409);

    static float overhead[128 * 128], goal[128 * 128], object[32 * 32];
    drystack_step_result r;
    CHECK_STATUS(drystack_env_step(env, 0, &r), DRYSTACK_ERR_STATE); /* before reset */
    CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_env_reset(env, 42), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32), DRYSTACK_OK);
    int goal_px = 0, object_px = 0;
    for (int i = 0; i < 128 * 128; ++i) goal_px += goal[i] > 0;
    for (int i = 0; i < 32 * 32; ++i) object_px += object[i] > 0;
    CHECK(goal_px >= 4000 && goal_px <= 4096);
    CHECK(object_px > 50);
    CHECK_STATUS(drystack_env_maps(env, overhead, 100, NULL, 0, NULL, 0), DRYSTACK_ERR_BUFFER_TOO_SMALL);

    CHECK_STATUS(drystack_env_step(env, 9409, &r), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK(strstr(drystack_last_error(), "out of range") != NULL);
    CHECK_STATUS(drystack_env_step(env, 48 * 97 + 48, NULL), DRYSTACK_ERR_NULL_POINTER);

    double total = 0;
    for (uint32_t t = 1; t <= 3; ++t) {
        CHECK_STATUS(drystack_env_step(env, 40 * 97 + 30 + 10 * t, &r), DRYSTACK_OK);
        CHECK(r.t == t);
        CHECK(r.truncated == 0);
        CHECK(r.terminated == (t == 3));
        CHECK(r.placing_pose.position[2] > 0 && r.steps_controlled >= 1);
        CHECK(r.ad >= 0 && r.ad <= 1);
        total += r.reward;
    }
    CHECK(fabs(total - r.iou) < 1e-12); /* rewards add up to IoU_T */
    CHECK_STATUS(drystack_env_step(env, 0, &r), DRYSTACK_ERR_STATE); /* after the end */
    CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_OK);
    float top = 0;
    for (int i = 0; i < 128 * 128; ++i) top = overhead[i] > top ? overhead[i] : top;
    CHECK(top > 0.01f);
    drystack_env_free(env);
    drystack_env_free(NULL);
}

/* The fast mode from C: an episode that repeats bit for bit and differs
 * from the exact mode's (another engine), with the same rocks and goal. */
static void fast_episode(int32_t physics, drystack_step_result out[3]) {
    drystack_env_config cfg;
    CHECK_STATUS(drystack_env_config_default(&cfg), DRYSTACK_OK);
    CHECK(cfg.physics == DRYSTACK_PHYSICS_EXACT && cfg.solver_iterations == 0); /* the mode's own */
    cfg.episode_length = 3;
    cfg.physics = physics;
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 42), DRYSTACK_OK);
    for (uint32_t t = 0; t < 3; ++t)
        CHECK_STATUS(drystack_env_step(env, 40 * 97 + 40 + 10 * t, &out[t]), DRYSTACK_OK);
    CHECK(out[2].terminated == 1 && out[2].truncated == 0);
    drystack_env_free(env);
}

static void test_fast_physics(void) {
    drystack_step_result a[3], b[3], exact[3];
    fast_episode(DRYSTACK_PHYSICS_FAST, a);
    fast_episode(DRYSTACK_PHYSICS_FAST, b);
    fast_episode(DRYSTACK_PHYSICS_EXACT, exact);
    for (int t = 0; t < 3; ++t) {
        CHECK(a[t].iou == b[t].iou && a[t].ad == b[t].ad);
        CHECK(memcmp(&a[t].placed_pose, &b[t].placed_pose, sizeof a[t].placed_pose) == 0);
        /* The same placing pose (the maps do not depend on the engine for the first rock). */
        if (t == 0) CHECK(memcmp(&a[0].placing_pose, &exact[0].placing_pose, sizeof a[0].placing_pose) == 0);
        /* Ends its descent within a few centimetres of where the exact mode does. */
        double d = 0;
        for (int k = 0; k < 3; ++k) {
            double x = a[t].placed_pose.position[k] - exact[t].placed_pose.position[k];
            d += x * x;
        }
        CHECK(sqrt(d) < 0.05);
    }
}

static void test_bad_configs(void) {
    drystack_env_config cfg;
    drystack_env* env = NULL;
    drystack_env_config_default(&cfg);
    cfg.episode_length = 0;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_default(&cfg);
    cfg.goal_ratio = 1.5;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_default(&cfg);
    cfg.time_step = -1;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_default(&cfg);
    cfg.reward_metric = DRYSTACK_METRIC_DOR + 6;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_default(&cfg);
    cfg.solver_iterations = -3;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_default(&cfg);
    cfg.physics = DRYSTACK_PHYSICS_FAST + 1;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "physics") != NULL);
    CHECK(env == NULL);
    CHECK_STATUS(drystack_env_new(NULL, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_reset(NULL, 1), DRYSTACK_ERR_NULL_POINTER);
}

/* A placing yaw: 0 is the plain step bit for bit, a quarter turn is
 * recorded in the placing pose, a NaN yaw moves nothing. */
static void test_step_yaw(void) {
    drystack_env_config cfg;
    drystack_env_config_default(&cfg);
    cfg.episode_length = 2;
    drystack_env* a = NULL;
    drystack_env* b = NULL;
    CHECK_STATUS(drystack_env_new(&cfg, &a), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_new(&cfg, &b), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(a, 9), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(b, 9), DRYSTACK_OK);
    drystack_step_result ra, rb;
    CHECK_STATUS(drystack_env_step(a, 4704, &ra), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_step_yaw(b, 4704, 0.0, &rb), DRYSTACK_OK);
    CHECK(ra.reward == rb.reward && ra.iou == rb.iou && ra.ad == rb.ad && ra.t == rb.t);
    CHECK(memcmp(&ra.placed_pose, &rb.placed_pose, sizeof ra.placed_pose) == 0);
    CHECK(memcmp(&ra.placing_pose, &rb.placing_pose, sizeof ra.placing_pose) == 0);
    CHECK(ra.steps_controlled == rb.steps_controlled && ra.steps_free == rb.steps_free);
    static float before[128 * 128], after[128 * 128];
    CHECK_STATUS(drystack_env_maps(b, before, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_step_yaw(b, 4704, NAN, &rb), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "yaw") != NULL);
    CHECK_STATUS(drystack_env_maps(b, after, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_OK);
    CHECK(memcmp(before, after, sizeof before) == 0);
    CHECK_STATUS(drystack_env_step_yaw(b, 4704, 1.5707963267948966, &rb), DRYSTACK_OK);
    CHECK(rb.t == 2);
    const double* q = rb.placing_pose.orientation_xyzw;
    CHECK(fabs(2.0 * atan2(q[2], q[3]) - 1.5707963267948966) < 1e-12);
    drystack_env_free(a);
    drystack_env_free(b);
}

static void test_step_many(void) {
    drystack_env_config cfg;
    drystack_env_config_default(&cfg);
    cfg.episode_length = 2;
    drystack_env* envs[2] = {NULL, NULL};
    for (int k = 0; k < 2; ++k) {
        CHECK_STATUS(drystack_env_new(&cfg, &envs[k]), DRYSTACK_OK);
        CHECK_STATUS(drystack_env_reset(envs[k], 7), DRYSTACK_OK); /* same seed: same episode */
    }
    uint32_t actions[2] = {4704, 4704};
    drystack_step_result res[2];
    CHECK_STATUS(drystack_env_step_many((drystack_env* const*)envs, 2, actions, res), DRYSTACK_OK);
    CHECK(res[0].reward == res[1].reward && res[0].ad == res[1].ad);
    CHECK(memcmp(&res[0].placed_pose, &res[1].placed_pose, sizeof res[0].placed_pose) == 0);
    CHECK(res[0].steps_controlled == res[1].steps_controlled && res[0].steps_free == res[1].steps_free);
    drystack_env* twice[2] = {envs[0], envs[0]};
    CHECK_STATUS(drystack_env_step_many((drystack_env* const*)twice, 2, actions, res), DRYSTACK_ERR_INVALID_ARGUMENT);
    /* A bad action in environment 1 leaves environment 0 unstepped too. */
    static float before[128 * 128], after[128 * 128];
    CHECK_STATUS(drystack_env_maps(envs[0], before, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_OK);
    actions[1] = 10000;
    CHECK_STATUS(drystack_env_step_many((drystack_env* const*)envs, 2, actions, res), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK(strstr(drystack_last_error(), "environment 1") != NULL);
    CHECK_STATUS(drystack_env_maps(envs[0], after, 128 * 128, NULL, 0, NULL, 0), DRYSTACK_OK);
    CHECK(memcmp(before, after, sizeof before) == 0);
    actions[1] = actions[0];
    CHECK_STATUS(drystack_env_step_many((drystack_env* const*)envs, 2, actions, res), DRYSTACK_OK);
    CHECK(res[0].t == 2 && res[1].t == 2);
    /* A freed environment is a status, not a crash. */
    drystack_env_free(envs[1]);
    CHECK_STATUS(drystack_env_step_many((drystack_env* const*)envs, 2, actions, res), DRYSTACK_ERR_HANDLE);
    CHECK(strstr(drystack_last_error(), "environment 1") != NULL);
    CHECK_STATUS(drystack_env_reset(envs[1], 1), DRYSTACK_ERR_HANDLE);
    envs[1] = NULL;
    for (int k = 0; k < 2; ++k) drystack_env_free(envs[k]);
}

struct job {
    uint64_t seed;
    double iou;
    int status;
};

static void* run_episode(void* arg) {
    struct job* j = arg;
    drystack_env_config cfg;
    drystack_env_config_default(&cfg);
    cfg.episode_length = 2;
    drystack_env* env = NULL;
    j->status = drystack_env_new(&cfg, &env);
    if (j->status != DRYSTACK_OK) return NULL;
    j->status = drystack_env_reset(env, j->seed);
    drystack_step_result r;
    for (int t = 0; t < 2 && j->status == DRYSTACK_OK; ++t) j->status = drystack_env_step(env, 3000 + 2000 * t, &r);
    j->iou = r.iou;
    drystack_env_free(env);
    return NULL;
}

static void test_two_threads(void) {
    struct job jobs[2] = {{5, 0, -1}, {5, 0, -1}};
    pthread_t th[2];
    for (int k = 0; k < 2; ++k) CHECK(pthread_create(&th[k], NULL, run_episode, &jobs[k]) == 0);
    for (int k = 0; k < 2; ++k) pthread_join(th[k], NULL);
    CHECK(jobs[0].status == DRYSTACK_OK && jobs[1].status == DRYSTACK_OK);
    CHECK(jobs[0].iou == jobs[1].iou && jobs[0].iou > 0);
}

int main(void) {
    test_episode();
    test_bad_configs();
    test_fast_physics();
    test_step_yaw();
    test_step_many();
    test_two_threads();
    return finish("test_env");
}
