/* The environment through the C ABI: a full episode, every error status,
 * the vectorised step, and two threads with their own environments. */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <pthread.h>

/* A configuration of episodes of `rocks` rocks; the caller frees it. */
static drystack_env_config* config_of(uint32_t rocks) {
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, rocks), DRYSTACK_OK);
    return cfg;
}

static void test_episode(void) {
    drystack_env_config* cfg = config_of(3);
    /* The enums the setters take are in the header. */
    CHECK_STATUS(drystack_env_config_set_reward_metric(cfg, DRYSTACK_METRIC_IOU), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_rocks(cfg, DRYSTACK_ROCKS_STANDARD_TEST), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    /* The environment copied the configuration: it may go now. */
    drystack_env_config_free(cfg);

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
    drystack_env_config* cfg = config_of(3);
    CHECK_STATUS(drystack_env_config_set_physics(cfg, physics), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    drystack_env_config_free(cfg);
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

/* Every setter refuses a bad value at once and keeps the one it had: an
 * environment made afterwards is the one of the good values. */
static void test_bad_configs(void) {
    drystack_env_config* cfg = config_of(2);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_goal_ratio(cfg, 1.5), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_goal_ratio(cfg, NAN), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_time_step(cfg, -1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_reward_metric(cfg, DRYSTACK_METRIC_DOR + 6), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_reward_scale(cfg, INFINITY), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_rocks(cfg, 7), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_solver_iterations(cfg, -3), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_config_set_physics(cfg, DRYSTACK_PHYSICS_FAST + 1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "physics") != NULL);
    CHECK_STATUS(drystack_env_config_set_place_time_limit(cfg, 0.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 3), DRYSTACK_OK);
    drystack_step_result r;
    CHECK_STATUS(drystack_env_step(env, 4704, &r), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_step(env, 4704, &r), DRYSTACK_OK);
    CHECK(r.terminated == 1 && r.t == 2); /* still T = 2 */
    drystack_env_free(env);
    env = NULL;
    /* NULL and foreign handles. */
    CHECK_STATUS(drystack_env_config_set_episode_length(NULL, 3), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_config_new(NULL), DRYSTACK_ERR_NULL_POINTER);
    drystack_planner_config* planner = NULL;
    CHECK_STATUS(drystack_planner_config_new(&planner), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_new((const drystack_env_config*)(const void*)planner, &env),
                 DRYSTACK_ERR_HANDLE);
    CHECK(env == NULL);
    drystack_planner_config_free(planner);
    drystack_env_config_free(cfg);
    drystack_env_config_free(NULL);
    /* A freed configuration is a status, not a crash; a second free does nothing. */
    CHECK_STATUS(drystack_env_config_set_goal_ratio(cfg, 0.5), DRYSTACK_ERR_HANDLE);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_new(NULL, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_reset(NULL, 1), DRYSTACK_ERR_NULL_POINTER);
}

/* One rule for a physics blow-up or a placement past its time limit: the
 * step is DRYSTACK_OK with truncated = 1, and the episode is over. */
static void test_truncation_is_an_outcome(void) {
    drystack_env_config* cfg = config_of(3);
    CHECK_STATUS(drystack_env_config_set_place_time_limit(cfg, 0.02), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_reset(env, 4), DRYSTACK_OK);
    drystack_step_result r;
    CHECK_STATUS(drystack_env_step(env, 4704, &r), DRYSTACK_OK);
    CHECK(r.truncated == 1 && r.terminated == 0);
    CHECK_STATUS(drystack_env_step(env, 4704, &r), DRYSTACK_ERR_STATE);
    drystack_env_free(env);
}

/* A placing yaw: 0 is the plain step bit for bit, a quarter turn is
 * recorded in the placing pose, a NaN yaw moves nothing. */
static void test_step_yaw(void) {
    drystack_env_config* cfg = config_of(2);
    drystack_env* a = NULL;
    drystack_env* b = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &a), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_new(cfg, &b), DRYSTACK_OK);
    drystack_env_config_free(cfg);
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
    drystack_env_config* cfg = config_of(2);
    drystack_env* envs[2] = {NULL, NULL};
    for (int k = 0; k < 2; ++k) {
        CHECK_STATUS(drystack_env_new(cfg, &envs[k]), DRYSTACK_OK);
        CHECK_STATUS(drystack_env_reset(envs[k], 7), DRYSTACK_OK); /* same seed: same episode */
    }
    drystack_env_config_free(cfg);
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
    drystack_env_config* cfg = NULL;
    j->status = drystack_env_config_new(&cfg);
    if (j->status != DRYSTACK_OK) return NULL;
    j->status = drystack_env_config_set_episode_length(cfg, 2);
    drystack_env* env = NULL;
    if (j->status == DRYSTACK_OK) j->status = drystack_env_new(cfg, &env);
    drystack_env_config_free(cfg);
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
    test_truncation_is_an_outcome();
    test_fast_physics();
    test_step_yaw();
    test_step_many();
    test_two_threads();
    return finish("test_env");
}
