/* Thousands of bad argument combinations thrown at every exported function:
 * NULLs, wrong shapes and lengths, NaN and infinite values, huge sizes,
 * out-of-range actions and indices, unknown names, files and folders, and
 * handles that were freed already or are of another type. Every buffer
 * really holds at least the length claimed for it (the contract), so what
 * is tested is the library's checking: every call returns a status, an
 * error status comes with a message, nothing crashes, and a refused call
 * changes nothing: not the environment's maps, not the caller's outputs.
 * Seeded: the same run each time. */
#define _DEFAULT_SOURCE /* mkdtemp, mkdir */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static uint32_t next(void) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)(rng >> 11);
}
static uint32_t pick(uint32_t n) { return next() % n; }

#define CAP (200 * 200)
static float fbuf[4][CAP];
static double dbuf[3 * CAP];
static uint32_t ubuf[3 * CAP];

static const double bad_doubles[] = {NAN, INFINITY, -INFINITY, -1.0, 0.0, 1e300, 1.0 / 256.0, 0.25, 3.0};
static double any_double(void) { return bad_doubles[pick(sizeof bad_doubles / sizeof bad_doubles[0])]; }
static const size_t sides[] = {0, 1, 16, 31, 32, 33, 64, 97, 127, 128, 129, 200};
static size_t any_side(void) { return sides[pick(sizeof sides / sizeof sides[0])]; }

static void poison(float* f, size_t n) {
    for (size_t k = 0; k < n; ++k) {
        uint32_t r = pick(100);
        f[k] = r == 0 ? NAN : r == 1 ? INFINITY : r < 50 ? 0.0f : (float)(pick(1000)) / 4000.0f;
    }
}

static int calls = 0, errors = 0, stale_refused = 0;
/* The function the last status came from, and each (function, status)
 * pair seen: printed at the end for the test that checks each status is in
 * its function's documentation. */
static const char* g_fn = "";
#define CALL(f, ...) (g_fn = #f, f(__VA_ARGS__))
enum { MAX_SEEN = 1024 };
static const char* seen_fn[MAX_SEEN];
static int seen_status[MAX_SEEN];
static int n_seen = 0;

static void seen(drystack_status st) {
    ++calls;
    int known = 0;
    for (int k = 0; k < n_seen && !known; ++k) known = seen_status[k] == st && strcmp(seen_fn[k], g_fn) == 0;
    if (!known && n_seen < MAX_SEEN && g_fn[0] != '\0') {
        seen_fn[n_seen] = g_fn;
        seen_status[n_seen++] = st;
    }
    g_fn = "";
    CHECK(st == DRYSTACK_OK || (st < 0 && st >= -100));
    if (st != DRYSTACK_OK) {
        ++errors;
        CHECK(drystack_last_error()[0] != '\0');
        CHECK(strcmp(drystack_status_str(st), "unknown status") != 0);
    }
}

/* Outputs: each call's outputs are filled with a pattern first, and a
 * refused call must leave the pattern. */
static unsigned char shadow[sizeof(float) * CAP];
static void arm(void* p, size_t bytes) {
    if (p) memset(p, 0xA5, bytes);
}
static int armed(const void* p, size_t bytes) {
    if (!p) return 1;
    const unsigned char* c = (const unsigned char*)p;
    for (size_t k = 0; k < bytes; ++k)
        if (c[k] != 0xA5) return 0;
    return 1;
}

/* The environment's maps after its last accepted change. */
static float snap[2][2 * 128 * 128 + 32 * 32], now[2 * 128 * 128 + 32 * 32];
static void maps_of(drystack_env* e, float* dst) {
    CHECK_STATUS(drystack_env_maps(e, dst, 128 * 128, dst + 128 * 128, 128 * 128, dst + 2 * 128 * 128, 32 * 32),
                 DRYSTACK_OK);
}
static int unchanged(drystack_env* e, int k) {
    maps_of(e, now);
    return memcmp(now, snap[k], sizeof now) == 0;
}

/* A configuration changed by random setters, bad values among them (each
 * refused with a status and nothing changed); the caller frees it. */
static drystack_env_config* random_env_config(void) {
    drystack_env_config* c = NULL;
    CHECK_STATUS(drystack_env_config_new(&c), DRYSTACK_OK);
    for (uint32_t k = pick(4); k > 0; --k) {
        switch (pick(10)) {
            case 0: seen(drystack_env_config_set_episode_length(c, pick(4))); break;
            case 1: seen(drystack_env_config_set_time_step(c, pick(3) ? 0.01 : any_double())); break;
            case 2: seen(drystack_env_config_set_goal_ratio(c, pick(3) ? 0.25 : any_double())); break;
            case 3: seen(drystack_env_config_set_reward_metric(c, (int32_t)pick(6) - 1)); break;
            case 4: seen(drystack_env_config_set_reward_scale(c, any_double())); break;
            case 5: seen(drystack_env_config_set_rocks(c, (int32_t)pick(5) - 1)); break;
            case 6: seen(drystack_env_config_set_solver_iterations(c, (int32_t)pick(60) - 5)); break;
            case 7: seen(drystack_env_config_set_reference_heights(c, (int32_t)pick(3) - 1)); break;
            case 8: seen(drystack_env_config_set_physics(c, (int32_t)pick(4) - 1)); break;
            default: seen(drystack_env_config_set_place_time_limit(c, pick(2) ? 300.0 : any_double())); break;
        }
    }
    /* Episodes stay short whatever was set. */
    CHECK_STATUS(drystack_env_config_set_episode_length(c, 1 + pick(2)), DRYSTACK_OK);
    return c;
}

/* A cheap planner configuration (at most 2 proposals, a look-ahead of at
 * most 1) changed by random setters, bad values among them. */
static drystack_planner_config* random_planner_config(void) {
    drystack_planner_config* c = NULL;
    CHECK_STATUS(drystack_planner_config_new(&c), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(c, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(c, 1), DRYSTACK_OK);
    for (uint32_t k = pick(4); k > 0; --k) {
        switch (pick(7)) {
            case 0: seen(drystack_planner_config_set_candidates(c, pick(3))); break;
            case 1: seen(drystack_planner_config_set_yaws(c, pick(2) ? pick(3) : 5000 + pick(9))); break;
            case 2: seen(drystack_planner_config_set_depth(c, pick(4) == 0 ? 1 : pick(2) ? 0 : 65 + pick(9))); break;
            case 3: seen(drystack_planner_config_set_choose_rock(c, (int32_t)pick(2))); break;
            case 4: seen(drystack_planner_config_set_score(c, any_double(), 0.0, pick(2) ? 0.5 : any_double())); break;
            case 5: seen(drystack_planner_config_set_proposer(c, (int32_t)pick(4) - 1)); break;
            default: seen(drystack_planner_config_set_seed(c, next())); break;
        }
    }
    return c;
}

int main(void) {
    drystack_policy* policies[3] = {NULL, NULL, NULL};
    CHECK_STATUS(drystack_policy_new("cross-correlation", 1, &policies[0]), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_new("learned", 1, &policies[1]), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_new("random-goal", 1, &policies[2]), DRYSTACK_OK);
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 2), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 3), DRYSTACK_OK);
    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_standard(5, &rock), DRYSTACK_OK);
    drystack_env* env2 = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env2), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env2, 4), DRYSTACK_OK);
    drystack_env* envs_live[2] = {env, env2};
    maps_of(env, snap[0]);
    maps_of(env2, snap[1]);

    /* Handles freed before use, and handles of another type: never live
     * while they are passed (every temporary below is freed in its own case). */
    drystack_env* stale_env = NULL;
    drystack_policy* stale_policy = NULL;
    drystack_rock* stale_rock = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &stale_env), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_new("random", 1, &stale_policy), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_standard(6, &stale_rock), DRYSTACK_OK);
    drystack_env_free(stale_env);
    drystack_policy_free(stale_policy);
    drystack_rock_free(stale_rock);
    drystack_env_free(stale_env); /* a double free does nothing */
    drystack_rock_free(stale_rock);
    drystack_env* const bad_envs[3] = {stale_env, (drystack_env*)rock, (drystack_env*)policies[0]};
    drystack_rock* const bad_rocks[3] = {stale_rock, (drystack_rock*)env, (drystack_rock*)policies[1]};
    drystack_policy* const bad_policies[3] = {stale_policy, (drystack_policy*)env, (drystack_policy*)rock};
    drystack_env_config* stale_cfg = NULL;
    drystack_planner_config* stale_planner = NULL;
    CHECK_STATUS(drystack_env_config_new(&stale_cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_new(&stale_planner), DRYSTACK_OK);
    drystack_env_config_free(stale_cfg);
    drystack_planner_config_free(stale_planner);
    drystack_env_config* const bad_cfgs[3] = {stale_cfg, (drystack_env_config*)rock,
                                              (drystack_env_config*)(void*)stale_planner};
    drystack_planner_config* const bad_planners[3] = {stale_planner, (drystack_planner_config*)(void*)cfg,
                                                      (drystack_planner_config*)env};
    /* A scene with a goal and one rock, and bad scene handles. */
    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(NULL, &scene), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_set_goal(scene, 0.1, 0.1, 0.3, 0.3), DRYSTACK_OK);
    const drystack_pose rest = {{0.2, 0.2, 0.03}, {0.0, 0.0, 0.0, 1.0}};
    CHECK_STATUS(drystack_scene_add_rock(scene, rock, &rest), DRYSTACK_OK);
    drystack_scene* stale_scene = NULL;
    CHECK_STATUS(drystack_scene_new(NULL, &stale_scene), DRYSTACK_OK);
    drystack_scene_free(stale_scene);
    drystack_scene* const bad_scenes[3] = {stale_scene, (drystack_scene*)rock, (drystack_scene*)env};
    uint32_t scene_rocks = 1;

    /* Folders: one good rock, one malformed, and files to write into. */
    char tmp[] = "/tmp/drystack-fuzz-XXXXXX";
    CHECK(mkdtemp(tmp) != NULL);
    char good_dir[64], bad_dir[64], paths[6][96];
    snprintf(good_dir, sizeof good_dir, "%s/good", tmp);
    snprintf(bad_dir, sizeof bad_dir, "%s/bad", tmp);
    mkdir(good_dir, 0755);
    mkdir(bad_dir, 0755);
    {
        char obj[96], urdf[96];
        snprintf(obj, sizeof obj, "%s/rock_0.obj", good_dir);
        snprintf(urdf, sizeof urdf, "%s/rock_0.urdf", good_dir);
        CHECK_STATUS(drystack_rock_write_obj(rock, obj), DRYSTACK_OK);
        CHECK_STATUS(drystack_rock_write_urdf(rock, urdf, "rock_0.obj"), DRYSTACK_OK);
        snprintf(obj, sizeof obj, "%s/rock_0.obj", bad_dir);
        snprintf(urdf, sizeof urdf, "%s/rock_0.urdf", bad_dir);
        FILE* f = fopen(obj, "w");
        if (f) { fputs("v 0 0 0\nv 1 0 nan\nf 1 2 9\n", f); fclose(f); }
        CHECK_STATUS(drystack_rock_write_urdf(rock, urdf, "rock_0.obj"), DRYSTACK_OK);
    }
    snprintf(paths[0], sizeof paths[0], "%s/out.obj", tmp);
    snprintf(paths[1], sizeof paths[1], "%s/no/such/dir/out.obj", tmp);
    snprintf(paths[2], sizeof paths[2], "%s", tmp);
    snprintf(paths[3], sizeof paths[3], "%s", "");
    snprintf(paths[4], sizeof paths[4], "%s/out.urdf", tmp);
    snprintf(paths[5], sizeof paths[5], "%s", "/proc/no-writing-here.obj");
    const char* dirs[] = {"", "/no/such/folder", good_dir, bad_dir, tmp, "Cargo.toml"};
    CHECK(drystack_version()[0] != '\0');
    CHECK(drystack_abi_version() == DRYSTACK_ABI_VERSION);
    const char* names[] = {"", "learned ", "LEARNED", "cross", "random-goal\n", "q-network", "height"};
    const char* files[] = {"", "/", "Cargo.toml", "no/such.safetensors", "include/drystack.h", "models"};

    /* DRYSTACK_FUZZ_ITERATIONS shortens the run (valgrind's pass). */
    const char* env_iters = getenv("DRYSTACK_FUZZ_ITERATIONS");
    const int iterations = env_iters ? atoi(env_iters) : 3000;
    for (int it = 0; it < iterations; ++it) {
        for (int k = 0; k < 4; ++k) poison(fbuf[k], 128 * 128 + 64);
        drystack_policy* p = pick(8) == 0 ? NULL : pick(12) == 0 ? bad_policies[pick(3)] : policies[pick(3)];
        drystack_env* e_any = pick(10) == 0 ? NULL : pick(8) == 0 ? bad_envs[pick(3)] : envs_live[pick(2)];
        drystack_rock* r_any = pick(10) == 0 ? NULL : pick(6) == 0 ? bad_rocks[pick(3)] : rock;
        if (pick(8) == 0) {
            int k = (int)pick(2);
            seen(drystack_env_reset(envs_live[k], pick(5)));
            maps_of(envs_live[k], snap[k]);
        }
        int stale_call = 0;
        int env_call = 0;
        drystack_status st = DRYSTACK_OK;
        const float* o = pick(10) == 0 ? NULL : fbuf[0];
        const float* g = pick(10) == 0 ? NULL : fbuf[1];
        const float* n = pick(10) == 0 ? NULL : fbuf[2];
        size_t rows = any_side(), cols = pick(2) ? rows : any_side(), side = any_side();
        if (rows * cols > CAP || side * side > CAP) continue;
        uint32_t action = 0;
        int32_t has = 0;
        drystack_pose pose;
        drystack_scene* s_any = pick(10) == 0 ? NULL : pick(6) == 0 ? bad_scenes[pick(3)] : scene;
        switch (pick(35)) {
            case 0:
                arm(&action, sizeof action);
                arm(&has, sizeof has);
                memcpy(shadow, fbuf[3], sizeof(float) * 128 * 128);
                stale_call = p != NULL && p != policies[0] && p != policies[1] && p != policies[2];
                st = CALL(drystack_policy_act, p, o, rows, cols, g, n, side, pick(6) ? &action : NULL,
                                         pick(2) ? fbuf[3] : NULL, pick(CAP), pick(2) ? &has : NULL);
                if (st != DRYSTACK_OK) {
                    CHECK(armed(&action, sizeof action) && armed(&has, sizeof has));
                    CHECK(memcmp(shadow, fbuf[3], sizeof(float) * 128 * 128) == 0);
                }
                break;
            case 1:
                arm(&action, sizeof action);
                arm(&pose, sizeof pose);
                stale_call = p != NULL && p != policies[0] && p != policies[1] && p != policies[2];
                st = CALL(drystack_policy_propose, p, o, rows, cols, g, n, side, any_double(), pick(6) ? &pose : NULL,
                                             pick(2) ? &action : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(&action, sizeof action) && armed(&pose, sizeof pose));
                break;
            case 2: {
                size_t nv = pick(40), nt = pick(40);
                for (size_t k = 0; k < 3 * nv; ++k) dbuf[k] = pick(20) == 0 ? any_double() : (pick(100) - 50) / 1000.0;
                for (size_t k = 0; k < 3 * nt; ++k) ubuf[k] = pick(45);
                size_t len = pick(CAP);
                arm(fbuf[3], sizeof(float) * len);
                st = CALL(drystack_object_map, pick(10) ? dbuf : NULL, nv, pick(10) ? ubuf : NULL, nt, any_double(),
                                         any_double(), side, pick(10) ? fbuf[3] : NULL, len);
                if (st != DRYSTACK_OK) CHECK(armed(fbuf[3], sizeof(float) * len));
                break;
            }
            case 3: {
                size_t np = pick(3) ? pick(500) : (size_t)1 << (40 + pick(20));
                size_t use = np > 500 ? 500 : np;
                for (size_t k = 0; k < 3 * use; ++k) dbuf[k] = pick(50) == 0 ? any_double() : pick(600) / 1000.0;
                size_t len = pick(CAP);
                arm(fbuf[3], sizeof(float) * len);
                /* A huge count with a short buffer breaks the contract; only pass
                 * it with NULL points, which must be refused before any read. */
                const double* pts = np > 500 ? NULL : (pick(10) ? dbuf : NULL);
                st = CALL(drystack_elevation_map, pts, np, any_double(), any_double(), any_double(),
                                            rows, cols, (int32_t)pick(4) - 1, pick(10) ? fbuf[3] : NULL, len);
                if (st != DRYSTACK_OK) CHECK(armed(fbuf[3], sizeof(float) * len));
                break;
            }
            case 4: {
                drystack_step_result r;
                uint32_t a = pick(3) ? pick(20000) : 9408;
                arm(&r, sizeof r);
                env_call = 1;
                st = pick(2) ? CALL(drystack_env_step, e_any, a, pick(10) ? &r : NULL)
                             : CALL(drystack_env_step_yaw, e_any, a, pick(2) ? any_double() : 0.5, pick(10) ? &r : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(&r, sizeof r));
                break;
            }
            case 5: {
                size_t lo = pick(CAP), lg = pick(CAP), lb = pick(2000);
                arm(fbuf[0], sizeof(float) * lo);
                arm(fbuf[1], sizeof(float) * lg);
                arm(fbuf[2], sizeof(float) * lb);
                float* bo = pick(8) ? fbuf[0] : NULL;
                float* bg = pick(8) ? fbuf[1] : NULL;
                float* bb = pick(8) ? fbuf[2] : NULL;
                st = CALL(drystack_env_maps, e_any, bo, lo, bg, lg, bb, lb);
                if (st != DRYSTACK_OK)
                    CHECK(armed(fbuf[0], sizeof(float) * lo) && armed(fbuf[1], sizeof(float) * lg) &&
                          armed(fbuf[2], sizeof(float) * lb));
                break;
            }
            case 6: {
                drystack_env_config* c = random_env_config();
                const drystack_env_config* use = pick(10) == 0 ? NULL : pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                stale_call = use != NULL && use != c;
                drystack_env* e = NULL;
                st = CALL(drystack_env_new, use, pick(10) ? &e : NULL);
                CHECK((st == DRYSTACK_OK) == (e != NULL));
                drystack_env_free(e);
                drystack_env_config_free(c);
                break;
            }
            case 7: {
                drystack_policy* q = NULL;
                st = pick(2) ? CALL(drystack_policy_new, pick(8) ? names[pick(7)] : NULL, next(), pick(8) ? &q : NULL)
                             : CALL(drystack_policy_load, pick(8) ? files[pick(6)] : NULL, pick(8) ? &q : NULL);
                CHECK((st == DRYSTACK_OK) == (q != NULL));
                drystack_policy_free(q);
                break;
            }
            case 8: {
                drystack_rock* r = NULL;
                if (pick(3) == 0) {
                    size_t nv = pick(12), nt = pick(14);
                    for (size_t k = 0; k < 3 * nv; ++k) dbuf[k] = pick(10) == 0 ? any_double() : (pick(100) - 50) / 1000.0;
                    for (size_t k = 0; k < 3 * nt; ++k) ubuf[k] = pick(14);
                    st = CALL(drystack_rock_from_mesh, pick(10) ? dbuf : NULL, nv, pick(10) ? ubuf : NULL, nt, any_double(),
                                                 any_double(), pick(8) ? &r : NULL);
                } else {
                    st = pick(2) ? CALL(drystack_rock_generate, any_double(), pick(9), any_double(), next(), pick(8) ? &r : NULL)
                                 : CALL(drystack_rock_standard, pick(3) ? pick(5500) : 5500 + pick(99), pick(8) ? &r : NULL);
                }
                CHECK((st == DRYSTACK_OK) == (r != NULL));
                drystack_rock_free(r);
                break;
            }
            case 9: {
                size_t lv = pick(600), lt = pick(600);
                arm(dbuf, sizeof(double) * lv);
                arm(ubuf, sizeof(uint32_t) * lt);
                stale_call = r_any != NULL && r_any != rock;
                st = CALL(drystack_rock_mesh, r_any, pick(8) ? dbuf : NULL, lv, pick(8) ? ubuf : NULL, lt);
                if (st != DRYSTACK_OK) CHECK(armed(dbuf, sizeof(double) * lv) && armed(ubuf, sizeof(uint32_t) * lt));
                break;
            }
            case 10: {
                drystack_env_config* c = pick(3) ? NULL : random_env_config();
                const drystack_env_config* use = pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                double z = any_double();
                drystack_drop_result r;
                arm(&r, sizeof r);
                stale_call = (r_any != NULL && r_any != rock) || (use != NULL && use != c);
                st = CALL(drystack_drop, r_any, use, any_double(), pick(2) ? 0.25 : any_double(), pick(2) ? &z : NULL,
                                   pick(10) ? &r : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(&r, sizeof r));
                else CHECK(r.truncated == 0 || r.truncated == 1);
                drystack_env_config_free(c);
                break;
            }
            case 11: {
                size_t a[3];
                arm(a, sizeof a);
                env_call = 1;
                st = CALL(drystack_env_dims, e_any, pick(8) ? &a[0] : NULL, pick(8) ? &a[1] : NULL, pick(8) ? &a[2] : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(a, sizeof a));
                else CHECK(a[0] == 128 && a[1] == 32 && a[2] == 9409);
                break;
            }
            case 12: {
                drystack_env* e = NULL;
                drystack_env_config* c = random_env_config();
                st = CALL(drystack_env_new_from_dir, pick(6) ? c : NULL, pick(10) ? dirs[pick(6)] : NULL, pick(10) ? &e : NULL);
                CHECK((st == DRYSTACK_OK) == (e != NULL));
                drystack_env_free(e);
                drystack_env_config_free(c);
                break;
            }
            case 13: {
                const drystack_rock* list[4];
                size_t nr = pick(5);
                for (size_t k = 0; k < nr; ++k) list[k] = pick(6) == 0 ? r_any : rock;
                drystack_env* e = NULL;
                st = CALL(drystack_env_new_from_rocks, pick(6) ? cfg : NULL, pick(10) ? list : NULL, nr, pick(10) ? &e : NULL);
                CHECK((st == DRYSTACK_OK) == (e != NULL));
                drystack_env_free(e);
                break;
            }
            case 14: {
                drystack_rock* r = NULL;
                env_call = 1;
                st = CALL(drystack_env_next_rock, e_any, pick(10) ? &r : NULL);
                CHECK((st == DRYSTACK_OK) == (r != NULL));
                drystack_rock_free(r);
                break;
            }
            case 15: {
                drystack_env* list[3];
                size_t ne = pick(4);
                for (size_t k = 0; k < ne; ++k) {
                    list[k] = pick(4) == 0 ? e_any : envs_live[k % 2];
                    if (list[k] != NULL && list[k] != env && list[k] != env2) stale_call = 1;
                }
                uint32_t acts[3];
                for (size_t k = 0; k < 3; ++k) acts[k] = pick(3) ? pick(9409) : pick(3) ? 9409 + pick(100) : UINT32_MAX;
                drystack_step_result rs[3];
                arm(rs, sizeof rs);
                st = CALL(drystack_env_step_many, pick(10) ? list : NULL, ne, pick(10) ? acts : NULL, pick(10) ? rs : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(rs, sizeof rs));
                break;
            }
            case 16: {
                size_t a[2];
                arm(a, sizeof a);
                stale_call = r_any != NULL && r_any != rock;
                st = CALL(drystack_rock_counts, r_any, pick(8) ? &a[0] : NULL, pick(8) ? &a[1] : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(a, sizeof a));
                break;
            }
            case 17: {
                double m[1 + 3 + 9];
                arm(m, sizeof m);
                stale_call = r_any != NULL && r_any != rock;
                st = CALL(drystack_rock_mass_properties, r_any, pick(8) ? &m[0] : NULL, pick(8) ? &m[1] : NULL,
                                                   pick(8) ? &m[4] : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(m, sizeof m));
                else CHECK(m[0] > 0.0 && isfinite(m[1]));
                break;
            }
            case 20: {
                /* Setters on live, freed and foreign configurations. */
                drystack_env_config* c = pick(6) ? bad_cfgs[pick(3)] : NULL;
                drystack_planner_config* q = pick(6) ? bad_planners[pick(3)] : NULL;
                stale_call = 1;
                switch (pick(5)) {
                    case 0: st = CALL(drystack_env_config_set_goal_ratio, c, 0.25); break;
                    case 1: st = CALL(drystack_env_config_set_physics, c, DRYSTACK_PHYSICS_FAST); break;
                    case 2: st = CALL(drystack_env_config_set_place_time_limit, c, 300.0); break;
                    case 3: st = CALL(drystack_planner_config_set_yaws, q, 2); break;
                    default: st = CALL(drystack_planner_config_set_seed, q, 5); break;
                }
                if (pick(10) == 0) {
                    drystack_env_config* fresh = NULL;
                    seen(drystack_env_config_new(pick(4) ? &fresh : NULL));
                    drystack_env_config_free(fresh);
                    drystack_planner_config* fresh_p = NULL;
                    seen(drystack_planner_config_new(pick(4) ? &fresh_p : NULL));
                    drystack_planner_config_free(fresh_p);
                }
                break;
            }
            case 21: {
                /* Any code has a static description; unknown ones say so. */
                int32_t code = pick(2) ? (int32_t)next() : -(int32_t)pick(120);
                const char* text = drystack_status_str(code);
                CHECK(text != NULL && text[0] != '\0');
                int32_t applied = -1;
                CHECK_STATUS(drystack_retain_freed_memory(pick(2) ? &applied : NULL), DRYSTACK_OK);
                st = DRYSTACK_OK;
                break;
            }
            case 22: {
                /* Goals, rocks and counts; a refused call adds nothing. */
                int stale_scene_arg = s_any != NULL && s_any != scene;
                drystack_pose p = rest;
                if (pick(3) == 0) p.position[pick(3)] = any_double();
                if (pick(3) == 0) p.orientation_xyzw[pick(4)] = any_double();
                uint32_t count = 0;
                arm(&count, sizeof count);
                int grow = scene_rocks < 3; /* plans stay cheap */
                switch (pick(4)) {
                    case 0:
                        stale_call = stale_scene_arg;
                        st = CALL(drystack_scene_set_goal, s_any, any_double(), pick(2) ? 0.1 : any_double(),
                                                     pick(2) ? 0.3 : any_double(), any_double());
                        break;
                    case 1:
                        stale_call = stale_scene_arg || (grow && r_any != NULL && r_any != rock);
                        st = grow ? CALL(drystack_scene_add_rock, s_any, r_any, pick(8) ? &p : NULL)
                                  : CALL(drystack_scene_rock_count, s_any, pick(8) ? &count : NULL);
                        if (st == DRYSTACK_OK && grow) ++scene_rocks;
                        break;
                    case 2:
                        stale_call = stale_scene_arg;
                        st = CALL(drystack_scene_rock_count, s_any, pick(8) ? &count : NULL);
                        if (st == DRYSTACK_OK) CHECK(count == scene_rocks);
                        else CHECK(armed(&count, sizeof count));
                        break;
                    default: {
                        drystack_scene* t = NULL;
                        drystack_env_config* c = random_env_config();
                        const drystack_env_config* use = pick(8) == 0 ? NULL : pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                        stale_call = use != NULL && use != c;
                        st = CALL(drystack_scene_new, use, pick(10) ? &t : NULL);
                        CHECK((st == DRYSTACK_OK) == (t != NULL));
                        drystack_scene_free(t);
                        drystack_env_config_free(c);
                        break;
                    }
                }
                if (st != DRYSTACK_OK && s_any == scene) {
                    uint32_t now_count = 0;
                    CHECK_STATUS(drystack_scene_rock_count(scene, &now_count), DRYSTACK_OK);
                    CHECK(now_count == scene_rocks);
                }
                break;
            }
            case 23: {
                /* Plans: cheap settings (at most 2 proposals, no look-ahead) so
                 * that the accepted ones cost a few placements. */
                drystack_planner_config* pc = random_planner_config();
                /* Never NULL: the defaults' 48 proposals are too dear for thousands of calls. */
                const drystack_planner_config* use = pick(8) == 0 ? bad_planners[pick(3)] : pc;
                if (use != pc) stale_call = 1;
                const drystack_rock* list[2];
                size_t nr = pick(3);
                for (size_t k = 0; k < nr; ++k) list[k] = pick(6) == 0 ? r_any : rock;
                for (size_t k = 0; k < nr; ++k)
                    if (list[k] != NULL && list[k] != rock) stale_call = 1;
                if (s_any != NULL && s_any != scene) stale_call = 1;
                drystack_placement out;
                arm(&out, sizeof out);
                st = CALL(drystack_scene_plan, s_any, pick(10) ? list : NULL, nr, use, pick(10) ? &out : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(&out, sizeof out));
                else CHECK(out.rock < nr && out.action < 97 * 97 && isfinite(out.pose.position[2]));
                drystack_planner_config_free(pc);
                break;
            }
            case 24: {
                /* Decisions with yaw, from maps. */
                double yaw = 0.0;
                arm(&action, sizeof action);
                arm(&yaw, sizeof yaw);
                arm(&pose, sizeof pose);
                stale_call = p != NULL && p != policies[0] && p != policies[1] && p != policies[2];
                if (pick(2)) {
                    st = CALL(drystack_policy_act_with_yaw, p, o, rows, cols, g, n, side, pick(6) ? &action : NULL,
                                                      pick(6) ? &yaw : NULL);
                    if (st != DRYSTACK_OK) CHECK(armed(&action, sizeof action) && armed(&yaw, sizeof yaw));
                    else CHECK(isfinite(yaw));
                } else {
                    st = CALL(drystack_policy_propose_yaw, p, o, rows, cols, g, n, side, any_double(),
                                                     pick(6) ? &pose : NULL, pick(2) ? &action : NULL);
                    if (st != DRYSTACK_OK) CHECK(armed(&action, sizeof action) && armed(&pose, sizeof pose));
                }
                break;
            }
            case 25: {
                /* Planner presets and the value weight. */
                if (pick(2)) {
                    const char* presets[] = {"lookahead", "lookahead-learned", "", "Lookahead", "learned", "lookahead "};
                    drystack_planner_config* q = NULL;
                    st = CALL(drystack_planner_config_new_preset, pick(8) ? presets[pick(6)] : NULL, pick(8) ? &q : NULL);
                    CHECK((st == DRYSTACK_OK) == (q != NULL));
                    drystack_planner_config_free(q);
                } else {
                    drystack_planner_config* pc = random_planner_config();
                    drystack_planner_config* use = pick(6) ? pc : pick(2) ? NULL : bad_planners[pick(3)];
                    stale_call = use != NULL && use != pc;
                    st = CALL(drystack_planner_config_set_value_weight, use, pick(2) ? 0.5 : any_double());
                    drystack_planner_config_free(pc);
                }
                break;
            }
            case 26: {
                /* Rocks from files in declared units. */
                const char* units[] = {"m", "mm", "auto", "", "feet", "M"};
                const char* from[] = {"", "/", "Cargo.toml", "no/such.ply", paths[0], NULL};
                char good[96], bad[96];
                snprintf(good, sizeof good, "%s/rock_0.obj", good_dir);
                snprintf(bad, sizeof bad, "%s/rock_0.obj", bad_dir);
                const char* path = pick(3) == 0 ? good : pick(2) ? bad : from[pick(6)];
                drystack_rock* r = NULL;
                st = CALL(drystack_rock_from_file, path, pick(8) ? units[pick(6)] : NULL, pick(2) ? 2700.0 : any_double(),
                                             pick(2) ? 0.6 : any_double(), pick(8) ? &r : NULL);
                CHECK((st == DRYSTACK_OK) == (r != NULL));
                drystack_rock_free(r);
                break;
            }
            case 27: {
                /* A rock's frame, pieces and resting faces. */
                stale_call = r_any != NULL && r_any != rock;
                double d[3 + 16];
                size_t count = 0;
                arm(d, sizeof d);
                arm(&count, sizeof count);
                switch (pick(5)) {
                    case 0:
                        st = CALL(drystack_rock_source_offset, r_any, pick(8) ? d : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(d, sizeof d));
                        break;
                    case 1:
                        st = CALL(drystack_rock_convex_pieces, r_any, pick(8) ? &count : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(&count, sizeof count));
                        else CHECK(count >= 1);
                        break;
                    case 2: {
                        size_t len = pick(20);
                        st = CALL(drystack_rock_stable_poses, r_any, pick(6) ? d : NULL, len, pick(8) ? &count : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(d, sizeof d) && armed(&count, sizeof count));
                        else CHECK(count >= 1);
                        break;
                    }
                    case 3: {
                        drystack_rock* r = NULL;
                        st = CALL(drystack_rock_resting, r_any, pick(3) ? pick(3) : pick(2) ? 1000 + pick(9) : SIZE_MAX,
                                                   pick(8) ? &r : NULL);
                        CHECK((st == DRYSTACK_OK) == (r != NULL));
                        drystack_rock_free(r);
                        break;
                    }
                    default: {
                        drystack_pose in = rest;
                        if (pick(3) == 0) in.position[pick(3)] = any_double();
                        if (pick(3) == 0) in.orientation_xyzw[pick(4)] = any_double();
                        arm(&pose, sizeof pose);
                        st = CALL(drystack_rock_source_pose, r_any, pick(8) ? &in : NULL, pick(8) ? &pose : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(&pose, sizeof pose));
                        else CHECK(isfinite(pose.position[0]) && isfinite(pose.orientation_xyzw[3]));
                        break;
                    }
                }
                break;
            }
            case 28: {
                /* A scene's accessors and tolerance. */
                stale_call = s_any != NULL && s_any != scene;
                double d[2];
                size_t z[3];
                arm(d, sizeof d);
                arm(z, sizeof z);
                arm(&pose, sizeof pose);
                switch (pick(4)) {
                    case 0:
                        /* Within [0, 0.05] m is accepted; restored below so later adds stay predictable. */
                        st = CALL(drystack_scene_set_tolerance, s_any, pick(2) ? 0.002 : any_double());
                        if (st == DRYSTACK_OK) CHECK_STATUS(drystack_scene_set_tolerance(s_any, 0.005), DRYSTACK_OK);
                        break;
                    case 1: {
                        uint32_t idx = pick(3) ? pick(scene_rocks + 2) : UINT32_MAX;
                        st = CALL(drystack_scene_rock_pose, s_any, idx, pick(8) ? &pose : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(&pose, sizeof pose));
                        else CHECK(idx < scene_rocks && isfinite(pose.position[2]));
                        break;
                    }
                    case 2:
                        st = CALL(drystack_scene_site, s_any, pick(6) ? &d[0] : NULL, pick(6) ? &z[0] : NULL,
                                                 pick(6) ? &z[1] : NULL, pick(6) ? &z[2] : NULL,
                                                 pick(6) ? &d[1] : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(d, sizeof d) && armed(z, sizeof z));
                        break;
                    default:
                        st = CALL(drystack_scene_iou, s_any, pick(8) ? &d[0] : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(d, sizeof d));
                        else CHECK(d[0] >= 0.0 && d[0] <= 1.0);
                        break;
                }
                break;
            }
            case 29: {
                /* Sites: an environment's, and one made for stones. */
                double d[2];
                size_t z[3];
                arm(d, sizeof d);
                arm(z, sizeof z);
                if (pick(2)) {
                    env_call = 1;
                    size_t* zs[3] = {pick(6) ? &z[0] : NULL, pick(6) ? &z[1] : NULL, pick(6) ? &z[2] : NULL};
                    st = CALL(drystack_env_site, e_any, pick(6) ? &d[0] : NULL, zs[0], zs[1], zs[2], pick(6) ? &d[1] : NULL);
                    /* NULL outputs are skipped; the others hold the thesis's site. */
                    if (st == DRYSTACK_OK)
                        CHECK((!zs[0] || z[0] == 128) && (!zs[1] || z[1] == 128) && (!zs[2] || z[2] == 32));
                } else {
                    st = CALL(drystack_site_for_stones, pick(2) ? 1.7 : any_double(), pick(2) ? 0.8 : any_double(),
                                                  pick(2) ? 0.44 : any_double(), pick(2) ? 48 : any_side(),
                                                  pick(6) ? &d[0] : NULL, pick(6) ? &z[0] : NULL,
                                                  pick(6) ? &z[1] : NULL, pick(6) ? &d[1] : NULL);
                }
                if (st != DRYSTACK_OK) CHECK(armed(d, sizeof d) && armed(z, sizeof z));
                break;
            }
            case 30: {
                /* Sites and grounds on configurations, then an environment from them. */
                drystack_env_config* c = random_env_config();
                drystack_env_config* use = pick(8) == 0 ? NULL : pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                stale_call = use != NULL && use != c;
                switch (pick(3)) {
                    case 0:
                        st = CALL(drystack_env_config_set_site, use, pick(2) ? 1.0 / 256.0 : any_double(),
                                                          pick(2) ? 128 : any_side(), pick(2) ? 128 : any_side(),
                                                          pick(2) ? 32 : any_side(), pick(2) ? 0.375 : any_double());
                        break;
                    case 1: {
                        size_t nv = pick(40), nt = pick(40);
                        for (size_t k = 0; k < 3 * nv; ++k)
                            dbuf[k] = pick(30) == 0 ? any_double() : pick(500) / 1000.0;
                        for (size_t k = 0; k < 3 * nt; ++k) ubuf[k] = pick(42);
                        st = CALL(drystack_env_config_set_ground, use, pick(10) ? dbuf : NULL, nv, pick(10) ? ubuf : NULL, nt);
                        break;
                    }
                    default: {
                        size_t np = pick(3) ? pick(400) : (size_t)1 << (40 + pick(20));
                        size_t fill = np > 400 ? 400 : np;
                        for (size_t k = 0; k < 3 * fill; ++k)
                            dbuf[k] = pick(80) == 0 ? any_double() : pick(500) / 1000.0;
                        /* A huge count only with NULL points (refused before any read). */
                        const double* pts = np > 400 ? NULL : (pick(10) ? dbuf : NULL);
                        st = CALL(drystack_env_config_set_ground_points, use, pts, np, pick(2) ? 0.02 : any_double());
                        break;
                    }
                }
                if (pick(4) == 0 && !stale_call) {
                    seen(st);
                    drystack_env* e = NULL;
                    st = CALL(drystack_env_new, c, &e);
                    CHECK((st == DRYSTACK_OK) == (e != NULL));
                    drystack_env_free(e);
                }
                drystack_env_config_free(c);
                break;
            }
            case 31: {
                /* Settling by simulation, in a scene of its own. */
                drystack_scene* t = NULL;
                CHECK_STATUS(drystack_scene_new(NULL, &t), DRYSTACK_OK);
                drystack_pose in = rest;
                in.position[2] = 0.05;
                if (pick(3) == 0) in.position[pick(3)] = any_double();
                if (pick(3) == 0) in.orientation_xyzw[pick(4)] = any_double();
                drystack_scene* use = pick(8) == 0 ? bad_scenes[pick(3)] : pick(10) == 0 ? NULL : t;
                stale_call = (use != NULL && use != t) || (r_any != NULL && r_any != rock);
                arm(&pose, sizeof pose);
                st = CALL(drystack_scene_settle_rock, use, r_any, pick(8) ? &in : NULL, pick(8) ? &pose : NULL);
                uint32_t count = 0;
                CHECK_STATUS(drystack_scene_rock_count(t, &count), DRYSTACK_OK);
                if (st != DRYSTACK_OK) CHECK(armed(&pose, sizeof pose) && count == 0);
                else CHECK(count == 1 && pose.position[2] > 0.0);
                drystack_scene_free(t);
                break;
            }
            case 32: {
                /* Plans over a rock's faces: cheap settings, at most 2 faces. */
                drystack_planner_config* pc = random_planner_config();
                const drystack_planner_config* use = pick(8) == 0 ? bad_planners[pick(3)] : pc;
                stale_call = use != pc || (s_any != NULL && s_any != scene) || (r_any != NULL && r_any != rock);
                uint32_t faces = pick(3) ? pick(3) : 1000 + pick(9);
                drystack_placement out;
                uint32_t face = 0;
                drystack_pose src;
                arm(&out, sizeof out);
                arm(&face, sizeof face);
                arm(&src, sizeof src);
                st = CALL(drystack_scene_plan_faces, s_any, r_any, faces, use, pick(10) ? &out : NULL,
                                               pick(4) ? &face : NULL, pick(4) ? &src : NULL);
                if (st != DRYSTACK_OK) CHECK(armed(&out, sizeof out) && armed(&face, sizeof face) && armed(&src, sizeof src));
                else CHECK(out.action < 97 * 97 && isfinite(out.pose.position[2]));
                drystack_planner_config_free(pc);
                break;
            }
            case 34: {
                if (pick(2)) {
                    /* A pile of one or two rocks (the live one, a stale one or NULL). */
                    drystack_planner_config* pc = random_planner_config();
                    const drystack_planner_config* use = pick(8) == 0 ? bad_planners[pick(3)] : pc;
                    const drystack_rock* pile[2] = {r_any, pick(4) ? rock : r_any};
                    size_t n_pile = pick(6) ? 1 + pick(2) : 0;
                    stale_call = use != pc || (s_any != NULL && s_any != scene) || (r_any != NULL && r_any != rock);
                    drystack_placement out;
                    uint32_t face = 0;
                    arm(&out, sizeof out);
                    arm(&face, sizeof face);
                    st = CALL(drystack_scene_plan_pile, s_any, pick(10) ? pile : NULL, n_pile, pick(3) ? 1 : pick(3),
                                                  pick(3), use, pick(10) ? &out : NULL, pick(4) ? &face : NULL,
                                                  NULL);
                    if (st != DRYSTACK_OK) CHECK(armed(&out, sizeof out) && armed(&face, sizeof face));
                    else CHECK(out.rock < n_pile && isfinite(out.pose.position[2]));
                    drystack_planner_config_free(pc);
                } else {
                    /* A ground from a file that is not a scan, a missing one or NULL. */
                    drystack_env_config* c = random_env_config();
                    drystack_env_config* use = pick(8) == 0 ? NULL : pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                    stale_call = use != NULL && use != c;
                    static const char* units[4] = {"m", "mm", "auto", "cubits"};
                    double b[6];
                    arm(b, sizeof b);
                    st = CALL(drystack_env_config_set_ground_file, use, pick(10) ? paths[pick(6)] : NULL,
                                                             pick(5) ? units[pick(4)] : NULL,
                                                             pick(2) ? 0.0 : any_double(), (int32_t)pick(3),
                                                             pick(2) ? b : NULL);
                    if (st != DRYSTACK_OK) CHECK(armed(b, sizeof b));
                    drystack_env_config_free(c);
                }
                break;
            }
            case 33: {
                /* Placement error: the models, the robust settings, the last
                 * step's error, a scene's correction and its last spread. */
                switch (pick(5)) {
                    case 0: {
                        drystack_env_config* c = random_env_config();
                        drystack_env_config* use = pick(8) == 0 ? NULL : pick(8) == 0 ? bad_cfgs[pick(3)] : c;
                        stale_call = use != NULL && use != c;
                        st = CALL(drystack_env_config_set_placement_noise, use, pick(2) ? 0.008 : any_double(),
                                                                     pick(2) ? 0.05 : any_double(),
                                                                     pick(2) ? 0.0 : any_double());
                        drystack_env_config_free(c);
                        break;
                    }
                    case 1: {
                        drystack_planner_config* pc = random_planner_config();
                        drystack_planner_config* use = pick(6) ? pc : pick(2) ? NULL : bad_planners[pick(3)];
                        stale_call = use != NULL && use != pc;
                        switch (pick(5)) {
                            case 0: st = CALL(drystack_planner_config_set_robust, use, pick(3) ? pick(9) : 64 + pick(9),
                                                                            pick(2) ? 0.5 : any_double()); break;
                            case 1: st = CALL(drystack_planner_config_set_noise, use, pick(2) ? 0.008 : any_double(),
                                                                           any_double(), pick(2) ? 0.0 : any_double()); break;
                            case 2: st = CALL(drystack_planner_config_use_scene_noise, use); break;
                            case 3: st = CALL(drystack_planner_config_set_screening, use, pick(4), pick(4)); break;
                            default: st = CALL(drystack_planner_config_set_physics, use, (int32_t)pick(5) - 2); break;
                        }
                        drystack_planner_config_free(pc);
                        break;
                    }
                    case 2: {
                        drystack_placement_error pe;
                        arm(&pe, sizeof pe);
                        env_call = 1;
                        st = CALL(drystack_env_last_placement_error, e_any, pick(8) ? &pe : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(&pe, sizeof pe));
                        else CHECK(pe.exact == 1 && pe.dx == 0.0);
                        break;
                    }
                    case 3: {
                        /* A rock set to its own pose (accepted), or a bad pose or index (refused). */
                        stale_call = s_any != NULL && s_any != scene;
                        uint32_t idx = pick(3) ? pick(scene_rocks + 2) : UINT32_MAX;
                        drystack_pose in = rest;
                        if (idx < scene_rocks) CHECK_STATUS(drystack_scene_rock_pose(scene, idx, &in), DRYSTACK_OK);
                        if (pick(3) == 0) in.position[pick(3)] = any_double();
                        if (pick(3) == 0) in.orientation_xyzw[pick(4)] = any_double();
                        st = CALL(drystack_scene_set_rock_pose, s_any, idx, pick(8) ? &in : NULL);
                        break;
                    }
                    default: {
                        drystack_spread sp;
                        arm(&sp, sizeof sp);
                        stale_call = s_any != NULL && s_any != scene;
                        st = CALL(drystack_scene_last_spread, s_any, pick(8) ? &sp : NULL);
                        if (st != DRYSTACK_OK) CHECK(armed(&sp, sizeof sp));
                        else CHECK(sp.samples == 0 && isfinite(sp.mean));
                        break;
                    }
                }
                break;
            }
            case 18:
            case 19: {
                const char* path = pick(10) ? paths[pick(6)] : NULL;
                stale_call = r_any != NULL && r_any != rock;
                st = pick(2) ? CALL(drystack_rock_write_obj, r_any, path)
                             : CALL(drystack_rock_write_urdf, r_any, path, pick(8) ? "rock_0.obj" : pick(2) ? "" : NULL);
                break;
            }
        }
        seen(st);
        if (env_call && e_any != NULL && e_any != env && e_any != env2) stale_call = 1;
        if (stale_call) {
            CHECK(st != DRYSTACK_OK);
            stale_refused += st == DRYSTACK_ERR_HANDLE;
        }
        /* The environments' maps move only with an accepted step or reset. */
        for (int k = 0; k < 2; ++k) {
            if (st == DRYSTACK_OK) {
                maps_of(envs_live[k], snap[k]);
            } else {
                CHECK(unchanged(envs_live[k], k));
            }
        }
    }
    printf("fuzz: %d calls, %d refused (%d stale or foreign handles)\n", calls, errors, stale_refused);
    for (int k = 0; k < n_seen; ++k) printf("status-seen %s %s\n", seen_fn[k], drystack_status_str(seen_status[k]));
    CHECK(calls > iterations * 5 / 6 && errors > calls / 2 && stale_refused > iterations / 200);
    for (int k = 0; k < 3; ++k) drystack_policy_free(policies[k]);
    drystack_scene_free(scene);
    drystack_scene_free(scene); /* a double free does nothing */
    drystack_rock_free(rock);
    drystack_env_free(env);
    drystack_env_free(env2);
    drystack_env_config_free(cfg);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp);
    CHECK(system(cmd) == 0);
    return finish("test_fuzz");
}
