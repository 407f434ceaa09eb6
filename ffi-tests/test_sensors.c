/* Maps from a controller's data through the C ABI: a mesh's object map, a
 * point cloud's elevation map, and the same decisions as on the
 * environment's own maps; every error status. */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <stdlib.h>

static float overhead[128 * 128], goal[128 * 128], object[32 * 32], scanned[128 * 128];
static float mine[32 * 32];

static void test_object_map(void) {
    /* A cube of side 0.04 m centred on its frame's origin, outward faces. */
    const double h = 0.02;
    const double v[8 * 3] = {-h, -h, -h, h, -h, -h, h, h, -h, -h, h, -h,
                             -h, -h, h,  h, -h, h,  h, h, h,  -h, h, h};
    const uint32_t t[12 * 3] = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
    float map[32 * 32];
    for (int turn = 0; turn < 2; ++turn) {
        CHECK_STATUS(drystack_object_map(v, 8, t, 12, turn * 1.5707963267948966, 1.0 / 256.0, 32,
                                         map, 32 * 32),
                     DRYSTACK_OK);
        /* Samples at −0.0625 + (k + 1)/256 within ±0.02: k + 1 = 11..21, 11 × 11 pixels,
         * each 0.0625 + 0.02 deep below the plane 0.0625 m above the origin. */
        int covered = 0;
        for (int k = 0; k < 32 * 32; ++k) {
            if (map[k] > 0.0f) {
                ++covered;
                CHECK(fabs(map[k] - 0.0825) < 1e-6);
            }
        }
        CHECK(covered == 121);
    }
    /* A standard rock: its object map planned on flat ground rests it on the ground. */
    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_standard(17, &rock), DRYSTACK_OK);
    size_t nv = 0, nt = 0;
    CHECK_STATUS(drystack_rock_counts(rock, &nv, &nt), DRYSTACK_OK);
    double* rv = malloc(3 * nv * sizeof(double));
    uint32_t* rt = malloc(3 * nt * sizeof(uint32_t));
    CHECK_STATUS(drystack_rock_mesh(rock, rv, 3 * nv, rt, 3 * nt), DRYSTACK_OK);
    CHECK_STATUS(drystack_object_map(rv, nv, rt, nt, 0.0, 1.0 / 256.0, 32, mine, 32 * 32), DRYSTACK_OK);
    float deepest = 0.0f;
    for (int k = 0; k < 32 * 32; ++k) deepest = mine[k] > deepest ? mine[k] : deepest;
    CHECK(deepest > 0.0f && deepest < 0.125f);
    memset(overhead, 0, sizeof overhead);
    memset(goal, 0, sizeof goal);
    for (int u = 32; u < 96; ++u)
        for (int w = 32; w < 96; ++w) goal[u * 128 + w] = 0.25f;
    drystack_policy* cc = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &cc), DRYSTACK_OK);
    drystack_pose pose;
    CHECK_STATUS(drystack_policy_propose(cc, overhead, 128, 128, goal, mine, 32, 1.0 / 256.0, &pose, NULL),
                 DRYSTACK_OK);
    CHECK(fabs(pose.position[2] - (deepest - 0.0625)) < 1e-6);
    drystack_policy_free(cc);

    /* Errors: NULLs, an index past the vertices, bad sizes, a short buffer. */
    CHECK_STATUS(drystack_object_map(NULL, 8, t, 12, 0.0, 1.0 / 256.0, 32, map, 32 * 32),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_object_map(v, 8, t, 12, 0.0, 1.0 / 256.0, 32, NULL, 32 * 32),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_object_map(v, 7, t, 12, 0.0, 1.0 / 256.0, 32, map, 32 * 32),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "beyond the 7") != NULL);
    CHECK_STATUS(drystack_object_map(v, 8, t, 12, NAN, 1.0 / 256.0, 32, map, 32 * 32),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_object_map(v, 8, t, 12, 0.0, 0.0, 32, map, 32 * 32),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_object_map(v, 8, t, 12, 0.0, 1.0 / 256.0, 32, map, 100),
                 DRYSTACK_ERR_BUFFER_TOO_SMALL);
    CHECK_STATUS(drystack_object_map(v, 0, t, 0, 0.0, 1.0 / 256.0, 32, map, 32 * 32),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    free(rv);
    free(rt);
    drystack_rock_free(rock);
}

static void test_elevation_map(void) {
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 6), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_env_reset(env, 21), DRYSTACK_OK);
    drystack_policy* cc = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &cc), DRYSTACK_OK);
    drystack_step_result r;
    for (int k = 0; k < 5; ++k) {
        CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32),
                     DRYSTACK_OK);
        uint32_t a = 0;
        CHECK_STATUS(drystack_policy_act(cc, overhead, 128, 128, goal, object, 32, &a, NULL, 0, NULL),
                     DRYSTACK_OK);
        CHECK_STATUS(drystack_env_step(env, a, &r), DRYSTACK_OK);
    }
    CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32),
                 DRYSTACK_OK);
    /* The scan: the structure where the camera samples it, (i + 1, j)/256, plus
     * points below the surface and a stray one outside the map. */
    const double p = 1.0 / 256.0;
    size_t n = 0;
    double* pts = malloc((2 * 128 * 128 + 1) * 3 * sizeof(double));
    for (int i = 0; i < 128; ++i)
        for (int j = 0; j < 128; ++j) {
            if (overhead[i * 128 + j] <= 0.0f) continue;
            double x = (i + 1) * p, y = j * p, z = overhead[i * 128 + j];
            pts[3 * n] = x, pts[3 * n + 1] = y, pts[3 * n + 2] = z, ++n;
            pts[3 * n] = x + 0.3 * p, pts[3 * n + 1] = y, pts[3 * n + 2] = 0.5 * z, ++n;
        }
    pts[3 * n] = 2.0, pts[3 * n + 1] = 2.0, pts[3 * n + 2] = 1.0, ++n;
    CHECK_STATUS(drystack_elevation_map(pts, n, 0.5 * p, -0.5 * p, p, 128, 128, DRYSTACK_EMPTY_GROUND,
                                        scanned, 128 * 128),
                 DRYSTACK_OK);
    int same = 1;
    for (int k = 0; k < 128 * 128; ++k) same &= scanned[k] == overhead[k];
    CHECK(same);
    /* The same decision, and the same placing pose, from the scan. */
    drystack_pose a, b;
    uint32_t act_a = 0, act_b = 1;
    CHECK_STATUS(drystack_policy_propose(cc, overhead, 128, 128, goal, object, 32, p, &a, &act_a), DRYSTACK_OK);
    CHECK_STATUS(drystack_policy_propose(cc, scanned, 128, 128, goal, object, 32, p, &b, &act_b), DRYSTACK_OK);
    CHECK(act_a == act_b);
    for (int k = 0; k < 3; ++k) CHECK(a.position[k] == b.position[k]);
    /* Filling holes: never higher than the data around them. */
    CHECK_STATUS(drystack_elevation_map(pts, n, 0.5 * p, -0.5 * p, p, 128, 128,
                                        DRYSTACK_EMPTY_FILL_LOWEST, scanned, 128 * 128),
                 DRYSTACK_OK);
    float top = 0.0f;
    for (int k = 0; k < 128 * 128; ++k) top = overhead[k] > top ? overhead[k] : top;
    for (int k = 0; k < 128 * 128; ++k) CHECK(scanned[k] <= top && scanned[k] >= overhead[k]);
    /* Errors. */
    CHECK_STATUS(drystack_elevation_map(NULL, 3, 0, 0, p, 128, 128, 0, scanned, 128 * 128),
                 DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_elevation_map(pts, n, 0, 0, p, 128, 128, 7, scanned, 128 * 128),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "drystack_empty_cells") != NULL);
    CHECK_STATUS(drystack_elevation_map(pts, n, 0, 0, p, 128, 128, 0, scanned, 128),
                 DRYSTACK_ERR_BUFFER_TOO_SMALL);
    CHECK_STATUS(drystack_elevation_map(pts, n, 0, 0, -p, 128, 128, 0, scanned, 128 * 128),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    pts[4] = NAN;
    CHECK_STATUS(drystack_elevation_map(pts, n, 0, 0, p, 128, 128, 0, scanned, 128 * 128),
                 DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "point 1") != NULL);
    /* No points at all is an empty (ground) map. */
    CHECK_STATUS(drystack_elevation_map(NULL, 0, 0, 0, p, 4, 4, 0, scanned, 16), DRYSTACK_OK);
    CHECK(scanned[0] == 0.0f && scanned[15] == 0.0f);
    free(pts);
    drystack_policy_free(cc);
    drystack_env_free(env);
}

int main(void) {
    test_object_map();
    test_elevation_map();
    return finish("test_sensors");
}
