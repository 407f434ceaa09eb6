/* Policies and planning through the C ABI: create by name, act on maps from
 * an environment, plan a placing pose that matches the environment's own,
 * and every error status (NULLs, wrong sizes, NaN, empty goal, short buffers). */
#define _DEFAULT_SOURCE /* M_PI */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static float overhead[128 * 128], goal[128 * 128], object[32 * 32], values[97 * 97];

static void load_maps(drystack_env* env) {
    CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32),
                 DRYSTACK_OK);
}

static void test_act_and_plan(void) {
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 4), DRYSTACK_OK);
    /* the planner uses the heights as they are */
    CHECK_STATUS(drystack_env_config_set_reference_heights(cfg, 0), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_reset(env, 5), DRYSTACK_OK);

    drystack_policy* cc = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &cc), DRYSTACK_OK);
    for (int t = 0; t < 4; ++t) {
        load_maps(env);
        uint32_t action = 99999, planned_action = 99999;
        int32_t has = -1;
        CHECK_STATUS(drystack_policy_act(cc, overhead, 128, 128, goal, object, 32, &action, values,
                                         97 * 97, &has),
                     DRYSTACK_OK);
        CHECK(action < 9409 && has == 1);
        /* The chosen action has the best value in the map. */
        float best = -INFINITY;
        for (int k = 0; k < 97 * 97; ++k) best = values[k] > best ? values[k] : best;
        CHECK(values[action] <= best);
        drystack_pose pose;
        CHECK_STATUS(drystack_policy_propose(cc, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &pose,
                                   &planned_action),
                     DRYSTACK_OK);
        CHECK(planned_action == action);
        drystack_step_result r;
        CHECK_STATUS(drystack_env_step(env, action, &r), DRYSTACK_OK);
        /* The planner's pose is the environment's placing pose (maps copied as float). */
        for (int k = 0; k < 3; ++k) CHECK(fabs(pose.position[k] - r.placing_pose.position[k]) < 1e-6);
        CHECK(pose.orientation_xyzw[3] == 1.0 && pose.orientation_xyzw[0] == 0.0);
    }
    drystack_policy_free(cc);

    /* A different pixel size scales x and y (and the half-window in z). */
    CHECK_STATUS(drystack_env_reset(env, 6), DRYSTACK_OK);
    load_maps(env);
    drystack_policy* rg = NULL;
    CHECK_STATUS(drystack_policy_new("random-goal", 3, &rg), DRYSTACK_OK);
    drystack_pose a, b;
    uint32_t act_a = 0, act_b = 0;
    CHECK_STATUS(drystack_policy_propose(rg, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &a, &act_a), DRYSTACK_OK);
    drystack_policy_free(rg);
    rg = NULL;
    CHECK_STATUS(drystack_policy_new("random-goal", 3, &rg), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_propose(rg, overhead, 128, 128, goal, object, 32, 2.0 / 256.0, &b, &act_b), DRYSTACK_OK);
    CHECK(act_a == act_b); /* same seed, same maps, same choice */
    CHECK(fabs(b.position[0] - 2.0 * a.position[0]) < 1e-12);
    CHECK(fabs(b.position[1] - 2.0 * a.position[1]) < 1e-12);
    drystack_policy_free(rg);

    /* The random policy has no value map. */
    drystack_policy* rnd = NULL;
    CHECK_STATUS(drystack_policy_new("random", 1, &rnd), DRYSTACK_OK);
    uint32_t action = 0;
    int32_t has = -1;
    values[0] = 123.0f;
    CHECK_STATUS(drystack_policy_act(rnd, overhead, 128, 128, goal, object, 32, &action, values, 97 * 97, &has),
                 DRYSTACK_OK);
    CHECK(has == 0 && values[0] == 123.0f && action < 9409);
    CHECK_STATUS(drystack_policy_act(rnd, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_OK);
    drystack_policy_free(rnd);
    drystack_env_free(env);
}

static void test_errors(void) {
    drystack_policy* p = NULL;
    CHECK_STATUS(drystack_policy_new("greedy", 0, &p), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "unknown policy") != NULL);
    CHECK(p == NULL);
    CHECK_STATUS(drystack_policy_new(NULL, 0, &p), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_new("random", 0, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &p), DRYSTACK_OK);

    /* A simple scene: a goal rectangle, a square rock. */
    memset(overhead, 0, sizeof overhead);
    memset(goal, 0, sizeof goal);
    memset(object, 0, sizeof object);
    for (int u = 40; u < 100; ++u)
        for (int v = 30; v < 100; ++v) goal[u * 128 + v] = 0.25f;
    for (int a = 8; a < 24; ++a)
        for (int b = 8; b < 24; ++b) object[a * 32 + b] = 0.03f;
    uint32_t action = 0;
    drystack_pose pose;
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL), DRYSTACK_OK);

    CHECK_STATUS(drystack_policy_act(NULL, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_act(p, NULL, 128, 128, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 32, NULL, NULL, 0, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    /* Sizes the policy cannot take. */
    CHECK_STATUS(drystack_policy_act(p, overhead, 64, 256, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "64 × 256") != NULL);
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 16, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 32, &action, values, 100, NULL),
                 DRYSTACK_ERR_BUFFER_TOO_SMALL);
    /* NaN maps. */
    overhead[5 * 128 + 7] = NAN;
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "(5, 7)") != NULL);
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &pose, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    overhead[5 * 128 + 7] = 0.0f;
    object[3] = INFINITY;
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    object[3] = 0.0f;
    /* No goal. */
    static float empty[128 * 128];
    CHECK_STATUS(drystack_policy_act(p, overhead, 128, 128, empty, object, 32, &action, NULL, 0, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "goal") != NULL);
    /* Planning: bad pixel sizes, NULL pose, a rock that covers nothing. */
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, object, 32, 0.0, &pose, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, object, 32, NAN, &pose, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, NULL, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    static float nothing[32 * 32];
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, nothing, 32, 1.0 / 256.0, &pose, NULL),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    /* On flat ground a rock 0.03 m deep below the plane 0.0625 m above its origin rests with its origin at z = 0.03 − 0.0625. */
    CHECK_STATUS(drystack_policy_propose(p, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &pose, &action), DRYSTACK_OK);
    CHECK(fabs(pose.position[2] - (0.03f - 0.0625)) < 1e-7);
    CHECK(pose.position[0] == (action / 97) / 256.0 + 0.0625);
    CHECK(pose.position[1] == (action % 97) / 256.0 + 0.0625);
    drystack_policy_free(p);
    drystack_policy_free(NULL);
}

/* The shipped learned policy, by name and from its file, and the load errors. */
static void test_learned(void) {
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(NULL, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 3), DRYSTACK_OK);
    load_maps(env);
    drystack_policy* learned = NULL;
    CHECK_STATUS(drystack_policy_new("learned", 0, &learned), DRYSTACK_OK);
    uint32_t a = 99999, b = 99999;
    int32_t has = -1;
    CHECK_STATUS(drystack_policy_act(learned, overhead, 128, 128, goal, object, 32, &a, values,
                                     97 * 97, &has),
                 DRYSTACK_OK);
    CHECK(a < 9409 && has == 1);
    /* It observes at half the resolution: its actions lie on the even grid. */
    CHECK((a / 97) % 2 == 0 && (a % 97) % 2 == 0);
    for (int k = 0; k < 97 * 97; ++k) CHECK(values[k] <= values[a]);
    /* It places with yaw: one of its 8, a multiple of an eighth of a turn. */
    uint32_t c = 99999;
    double yaw = -1.0, yaw_loaded = -2.0;
    CHECK_STATUS(drystack_policy_act_with_yaw(learned, overhead, 128, 128, goal, object, 32, &c, &yaw),
                 DRYSTACK_OK);
    CHECK(c == a);
    CHECK(yaw != 0.0); /* here it turns the rock (7π/4 with the train-v2 network; 3π/4 with session 11's), so the propose check below sees a yaw */
    double eighths = yaw / (2.0 * 3.14159265358979323846 / 8.0);
    CHECK(yaw >= 0.0 && yaw < 6.3 && fabs(eighths - floor(eighths + 0.5)) < 1e-9);
    /* The same network from its file acts the same. */
    drystack_policy* loaded = NULL;
    CHECK_STATUS(drystack_policy_load("models/cpu-v2.safetensors", &loaded), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_act_with_yaw(loaded, overhead, 128, 128, goal, object, 32, &b, &yaw_loaded),
                 DRYSTACK_OK);
    CHECK(a == b && yaw == yaw_loaded);
    drystack_policy_free(loaded);
    /* Its proposal goes down at that yaw: the pose's orientation is the turn about the vertical. */
    drystack_pose pose;
    uint32_t proposed = 99999;
    CHECK_STATUS(drystack_policy_propose_yaw(learned, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &pose,
                                             &proposed),
                 DRYSTACK_OK);
    CHECK(proposed == a);
    CHECK(pose.orientation_xyzw[0] == 0.0 && pose.orientation_xyzw[1] == 0.0);
    CHECK(fabs(pose.orientation_xyzw[2] - sin(yaw / 2.0)) < 1e-15 && fabs(pose.orientation_xyzw[3] - cos(yaw / 2.0)) < 1e-15);
    CHECK(pose.position[0] == (a / 97) / 256.0 + 0.0625 && pose.position[1] == (a % 97) / 256.0 + 0.0625);
    CHECK(pose.position[2] > -0.0625 && pose.position[2] < 0.5);
    /* drystack_policy_propose keeps ABI 2's unrotated pose: the same action, identity orientation. */
    drystack_pose flat;
    CHECK_STATUS(drystack_policy_propose(learned, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &flat, &proposed),
                 DRYSTACK_OK);
    CHECK(proposed == a && flat.orientation_xyzw[2] == 0.0 && flat.orientation_xyzw[3] == 1.0);
    CHECK(flat.position[0] == pose.position[0] && flat.position[1] == pose.position[1]);
    /* A baseline's yaw is 0: both proposals are the same pose. */
    drystack_policy* base = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &base), DRYSTACK_OK);
    drystack_pose p0, p1;
    CHECK_STATUS(drystack_policy_propose(base, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &p0, NULL), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_propose_yaw(base, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &p1, NULL),
                 DRYSTACK_OK);
    CHECK(memcmp(&p0, &p1, sizeof p0) == 0);
    CHECK_STATUS(drystack_policy_propose_yaw(base, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, NULL, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    drystack_policy_free(base);
    /* Its predecessor, no longer embedded, still loads from its file. */
    drystack_policy* v1 = NULL;
    CHECK_STATUS(drystack_policy_load("models/cpu-v1.safetensors", &v1), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_act_with_yaw(v1, overhead, 128, 128, goal, object, 32, &b, &yaw_loaded),
                 DRYSTACK_OK);
    CHECK(b < 9409 && yaw_loaded == 0.0);
    drystack_policy_free(v1);
    drystack_policy_free(learned);
    drystack_env_free(env);

    /* A missing file, a truncated one and a foreign one: a status, and the file named. */
    drystack_policy* p = NULL;
    CHECK_STATUS(drystack_policy_load("no/such/model.safetensors", &p), DRYSTACK_ERR_IO);
    CHECK(strstr(drystack_last_error(), "no/such/model.safetensors") != NULL);
    CHECK(p == NULL);
    FILE* in = fopen("models/cpu-v1.safetensors", "rb");
    CHECK(in != NULL);
    static unsigned char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf, in);
    fclose(in);
    const char* cut = "target/drystack-ffi-truncated.safetensors";
    FILE* outf = fopen(cut, "wb");
    CHECK(outf != NULL);
    fwrite(buf, 1, n / 2, outf);
    fclose(outf);
    CHECK_STATUS(drystack_policy_load(cut, &p), DRYSTACK_ERR_PARSE);
    CHECK(strstr(drystack_last_error(), cut) != NULL);
    remove(cut);
    CHECK_STATUS(drystack_policy_load("Cargo.toml", &p), DRYSTACK_ERR_PARSE);
    CHECK(strstr(drystack_last_error(), "Cargo.toml") != NULL);
    CHECK(p == NULL);
    CHECK_STATUS(drystack_policy_load(NULL, &p), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_load("models/cpu-v1.safetensors", NULL), DRYSTACK_ERR_NULL_POINTER);
}

/* A network that scores 4 yaws (ffi-tests/yawed-4.safetensors, a small
 * untrained one): its decision carries a yaw, a multiple of a quarter turn,
 * and the same action as drystack_policy_act; the baselines' yaw is 0. */
static void test_yaw(void) {
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(NULL, &env), DRYSTACK_OK);
    drystack_policy* yawed = NULL;
    CHECK_STATUS(drystack_policy_load("ffi-tests/yawed-4.safetensors", &yawed), DRYSTACK_OK);
    drystack_policy* cc = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &cc), DRYSTACK_OK);
    int turned = 0;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
        CHECK_STATUS(drystack_env_reset(env, seed), DRYSTACK_OK);
        load_maps(env);
        uint32_t a = 99999, b = 99999;
        double yaw = -1.0;
        CHECK_STATUS(drystack_policy_act_with_yaw(yawed, overhead, 128, 128, goal, object, 32, &a, &yaw),
                     DRYSTACK_OK);
        CHECK_STATUS(drystack_policy_act(yawed, overhead, 128, 128, goal, object, 32, &b, NULL, 0, NULL),
                     DRYSTACK_OK);
        CHECK(a == b && a < 9409);
        double quarter = yaw / (M_PI / 2.0);
        CHECK(yaw >= 0.0 && yaw < 2.0 * M_PI && fabs(quarter - floor(quarter + 0.5)) < 1e-12);
        turned += yaw != 0.0;
        /* The environment steps with it. */
        drystack_step_result r;
        CHECK_STATUS(drystack_env_step_yaw(env, a, yaw, &r), DRYSTACK_OK);
        CHECK_STATUS(drystack_policy_act_with_yaw(cc, overhead, 128, 128, goal, object, 32, &a, &yaw),
                     DRYSTACK_OK);
        CHECK(yaw == 0.0);
    }
    printf("yawed network: %d of 6 decisions turned the rock\n", turned);
    double yaw = 0.0;
    uint32_t a = 0;
    CHECK_STATUS(drystack_policy_act_with_yaw(yawed, overhead, 128, 128, goal, object, 32, &a, NULL),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_act_with_yaw(yawed, overhead, 128, 128, goal, object, 32, NULL, &yaw),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_policy_act_with_yaw(NULL, overhead, 128, 128, goal, object, 32, &a, &yaw),
                 DRYSTACK_ERR_NULL_POINTER);
    drystack_policy_free(cc);
    drystack_policy_free(yawed);
    drystack_env_free(env);
}

int main(void) {
    test_act_and_plan();
    test_learned();
    test_yaw();
    test_errors();
    return finish("test_policy");
}
