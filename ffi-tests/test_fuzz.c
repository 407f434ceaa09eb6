/* Thousands of bad argument combinations thrown at the exported functions:
 * NULLs, wrong shapes and lengths, NaN and infinite values, out-of-range
 * actions and indices, unknown names and files. Every buffer really holds
 * at least the length claimed for it (the contract), so what is tested is
 * the library's checking: every call returns a status, an error status
 * comes with a message, and nothing crashes. Seeded: the same run each time. */
#include "drystack.h"
#include "check.h"

#include <math.h>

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

static int calls = 0, errors = 0;
static void seen(drystack_status st) {
    ++calls;
    CHECK(st == DRYSTACK_OK || (st < 0 && st >= -100));
    if (st != DRYSTACK_OK) {
        ++errors;
        CHECK(drystack_last_error()[0] != '\0');
        CHECK(strcmp(drystack_status_str(st), "unknown status") != 0);
    }
}

int main(void) {
    drystack_policy* policies[3] = {NULL, NULL, NULL};
    CHECK_STATUS(drystack_policy_new("cross-correlation", 1, &policies[0]), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_new("learned", 1, &policies[1]), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_new("random-goal", 1, &policies[2]), DRYSTACK_OK);
    drystack_env_config cfg;
    CHECK_STATUS(drystack_env_config_default(&cfg), DRYSTACK_OK);
    cfg.episode_length = 2;
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(&cfg, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 3), DRYSTACK_OK);
    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_standard(5, &rock), DRYSTACK_OK);
    const char* names[] = {"", "learned ", "LEARNED", "cross", "random-goal\n", "q-network", "height"};
    const char* files[] = {"", "/", "Cargo.toml", "no/such.safetensors", "include/drystack.h", "models"};

    /* DRYSTACK_FUZZ_ITERATIONS shortens the run (valgrind's pass). */
    const char* env_iters = getenv("DRYSTACK_FUZZ_ITERATIONS");
    const int iterations = env_iters ? atoi(env_iters) : 3000;
    for (int it = 0; it < iterations; ++it) {
        for (int k = 0; k < 4; ++k) poison(fbuf[k], 128 * 128 + 64);
        drystack_policy* p = pick(8) == 0 ? NULL : policies[pick(3)];
        const float* o = pick(10) == 0 ? NULL : fbuf[0];
        const float* g = pick(10) == 0 ? NULL : fbuf[1];
        const float* n = pick(10) == 0 ? NULL : fbuf[2];
        size_t rows = any_side(), cols = pick(2) ? rows : any_side(), side = any_side();
        if (rows * cols > CAP || side * side > CAP) continue;
        uint32_t action = 0;
        int32_t has = 0;
        drystack_pose pose;
        switch (pick(11)) {
            case 0:
                seen(drystack_policy_act(p, o, rows, cols, g, n, side, pick(6) ? &action : NULL,
                                         pick(2) ? fbuf[3] : NULL, pick(CAP), pick(2) ? &has : NULL));
                break;
            case 1:
                seen(drystack_plan(p, o, rows, cols, g, n, side, any_double(), pick(6) ? &pose : NULL,
                                   pick(2) ? &action : NULL));
                break;
            case 2: {
                size_t nv = pick(40), nt = pick(40);
                for (size_t k = 0; k < 3 * nv; ++k) dbuf[k] = pick(20) == 0 ? any_double() : (pick(100) - 50) / 1000.0;
                for (size_t k = 0; k < 3 * nt; ++k) ubuf[k] = pick(45);
                seen(drystack_object_map(pick(10) ? dbuf : NULL, nv, pick(10) ? ubuf : NULL, nt, any_double(),
                                         any_double(), side, pick(10) ? fbuf[3] : NULL, pick(CAP)));
                break;
            }
            case 3: {
                size_t np = pick(500);
                for (size_t k = 0; k < 3 * np; ++k) dbuf[k] = pick(50) == 0 ? any_double() : pick(600) / 1000.0;
                seen(drystack_elevation_map(pick(10) ? dbuf : NULL, np, any_double(), any_double(), any_double(),
                                            rows, cols, (int32_t)pick(4) - 1, pick(10) ? fbuf[3] : NULL,
                                            pick(CAP)));
                break;
            }
            case 4: {
                drystack_step_result r;
                uint32_t a = pick(3) ? pick(20000) : 9408;
                seen(drystack_env_step(pick(10) ? env : NULL, a, pick(10) ? &r : NULL));
                if (pick(4) == 0) seen(drystack_env_reset(env, pick(5)));
                break;
            }
            case 5:
                seen(drystack_env_maps(pick(10) ? env : NULL, pick(8) ? fbuf[0] : NULL, pick(CAP),
                                       pick(8) ? fbuf[1] : NULL, pick(CAP), pick(8) ? fbuf[2] : NULL, pick(2000)));
                break;
            case 6: {
                drystack_env_config c = cfg;
                c.episode_length = pick(4);
                c.time_step = pick(3) ? 0.01 : any_double();
                c.goal_ratio = pick(3) ? 0.25 : any_double();
                c.reward_metric = (int32_t)pick(6) - 1;
                c.rocks = (int32_t)pick(5) - 1;
                c.solver_iterations = (int32_t)pick(60) - 5;
                drystack_env* e = NULL;
                drystack_status st = drystack_env_new(pick(10) ? &c : NULL, pick(10) ? &e : NULL);
                seen(st);
                CHECK((st == DRYSTACK_OK) == (e != NULL));
                drystack_env_free(e);
                break;
            }
            case 7: {
                drystack_policy* q = NULL;
                drystack_status st = pick(2) ? drystack_policy_new(pick(8) ? names[pick(7)] : NULL, next(), pick(8) ? &q : NULL)
                                             : drystack_policy_load(pick(8) ? files[pick(6)] : NULL, pick(8) ? &q : NULL);
                seen(st);
                CHECK((st == DRYSTACK_OK) == (q != NULL));
                drystack_policy_free(q);
                break;
            }
            case 8: {
                drystack_rock* r = NULL;
                drystack_status st = pick(2) ? drystack_rock_generate(any_double(), pick(9), any_double(), next(), pick(8) ? &r : NULL)
                                             : drystack_rock_standard(pick(3) ? pick(5500) : 5500 + pick(99), pick(8) ? &r : NULL);
                seen(st);
                CHECK((st == DRYSTACK_OK) == (r != NULL));
                drystack_rock_free(r);
                break;
            }
            case 9:
                seen(drystack_rock_mesh(pick(10) ? rock : NULL, pick(8) ? dbuf : NULL, pick(600),
                                        pick(8) ? ubuf : NULL, pick(600)));
                break;
            case 10: {
                size_t nv = pick(12), nt = pick(12);
                for (size_t k = 0; k < 3 * nv; ++k) dbuf[k] = pick(10) == 0 ? any_double() : (pick(100) - 50) / 1000.0;
                for (size_t k = 0; k < 3 * nt; ++k) ubuf[k] = pick(14);
                const double com[3] = {0, 0, 0};
                drystack_drop_result r;
                seen(drystack_drop(pick(10) ? dbuf : NULL, nv, pick(10) ? ubuf : NULL, nt, any_double(),
                                   pick(10) ? com : NULL, any_double(), any_double(), any_double(), NULL,
                                   pick(10) ? &r : NULL));
                break;
            }
        }
    }
    printf("fuzz: %d calls, %d refused\n", calls, errors);
    CHECK(calls > iterations * 5 / 6 && errors > calls / 2);
    for (int k = 0; k < 3; ++k) drystack_policy_free(policies[k]);
    drystack_rock_free(rock);
    drystack_env_free(env);
    return finish("test_fuzz");
}
