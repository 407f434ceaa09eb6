/* Version, status strings, the last-error message, and a rock dropped on
 * the ground with its error paths, through the C ABI. */
#include "drystack.h"
#include "check.h"

#include <math.h>

/* A 8 x 5 x 3 cm box centred at the origin, 12 triangles, outward. */
static const double BOX_V[8 * 3] = {
    -0.04, -0.025, -0.015, 0.04, -0.025, -0.015, -0.04, 0.025, -0.015, 0.04, 0.025, -0.015,
    -0.04, -0.025, 0.015,  0.04, -0.025, 0.015,  -0.04, 0.025, 0.015,  0.04, 0.025, 0.015,
};
static const uint32_t BOX_T[12 * 3] = {
    0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
    2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5,
};

static void test_version(void) {
    char expected[32];
    snprintf(expected, sizeof expected, "%d.%d.%d", DRYSTACK_VERSION_MAJOR, DRYSTACK_VERSION_MINOR,
             DRYSTACK_VERSION_PATCH);
    CHECK(strcmp(drystack_version(), expected) == 0);
    CHECK(drystack_abi_version() == DRYSTACK_ABI_VERSION);
    CHECK(DRYSTACK_ABI_VERSION == 2);
    int32_t applied = -1;
#if defined(__GLIBC__)
    /* glibc has the allocator settings; calling twice is harmless. */
    CHECK_STATUS(drystack_retain_freed_memory(&applied), DRYSTACK_OK);
    CHECK(applied == 1);
    CHECK_STATUS(drystack_retain_freed_memory(NULL), DRYSTACK_OK);
#else
    CHECK_STATUS(drystack_retain_freed_memory(&applied), DRYSTACK_OK);
    CHECK(applied == 0);
#endif
}

static void test_status_strings(void) {
    const int32_t codes[] = {DRYSTACK_OK, DRYSTACK_ERR_NULL_POINTER, DRYSTACK_ERR_INVALID_ARGUMENT,
                             DRYSTACK_ERR_BUFFER_TOO_SMALL, DRYSTACK_ERR_OUT_OF_RANGE, DRYSTACK_ERR_IO,
                             DRYSTACK_ERR_PARSE, DRYSTACK_ERR_PHYSICS, DRYSTACK_ERR_TIME_LIMIT,
                             DRYSTACK_ERR_STATE, DRYSTACK_ERR_INTERNAL};
    size_t n = sizeof codes / sizeof codes[0];
    for (size_t i = 0; i < n; ++i) {
        const char* s = drystack_status_str(codes[i]);
        CHECK(s != NULL);
        CHECK(strncmp(s, "DRYSTACK_", 9) == 0);
        for (size_t k = 0; k < i; ++k) CHECK(strcmp(s, drystack_status_str(codes[k])) != 0);
    }
    CHECK(strcmp(drystack_status_str(DRYSTACK_OK), "DRYSTACK_OK: success") == 0);
    CHECK(strcmp(drystack_status_str(12345), "unknown status") == 0);
    CHECK(strcmp(drystack_status_str(-12345), "unknown status") == 0);
}

/* The box as a rock of granite-like density. */
static drystack_rock* box_rock(void) {
    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(BOX_V, 8, BOX_T, 12, 2400.0, 0.6, &rock), DRYSTACK_OK);
    return rock;
}

static void test_drop_errors(void) {
    drystack_drop_result r;
    memset(&r, 0x5a, sizeof r);
    drystack_drop_result untouched;
    memcpy(&untouched, &r, sizeof r); /* bytes, padding included: a struct copy may skip it */
    drystack_rock* rock = box_rock();

    CHECK_STATUS(drystack_drop(rock, NULL, 0.25, 0.25, NULL, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK(strstr(drystack_last_error(), "out") != NULL);
    CHECK_STATUS(drystack_drop(NULL, NULL, 0.25, 0.25, NULL, &r), DRYSTACK_ERR_NULL_POINTER);
    CHECK(strstr(drystack_last_error(), "rock") != NULL);
    CHECK_STATUS(drystack_drop(rock, NULL, NAN, 0.25, NULL, &r), DRYSTACK_ERR_INVALID_ARGUMENT);
    double z = INFINITY;
    CHECK_STATUS(drystack_drop(rock, NULL, 0.25, 0.25, &z, &r), DRYSTACK_ERR_INVALID_ARGUMENT);
    /* A configuration handle is not a rock, and a freed rock is no rock. */
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_drop((const drystack_rock*)(const void*)cfg, NULL, 0.25, 0.25, NULL, &r),
                 DRYSTACK_ERR_HANDLE);
    CHECK_STATUS(drystack_drop(rock, (const drystack_env_config*)(const void*)rock, 0.25, 0.25, NULL, &r),
                 DRYSTACK_ERR_HANDLE);
    drystack_env_config_free(cfg);
    drystack_rock_free(rock);
    CHECK_STATUS(drystack_drop(rock, NULL, 0.25, 0.25, NULL, &r), DRYSTACK_ERR_HANDLE);
    /* nothing was written on failure */
    CHECK(memcmp(&r, &untouched, sizeof r) == 0);
}

static void test_drop_box(void) {
    drystack_rock* rock = box_rock();
    drystack_drop_result r;
    CHECK_STATUS(drystack_drop(rock, NULL, 0.25, 0.25, NULL, &r), DRYSTACK_OK);
    CHECK(r.truncated == 0);
    /* It starts touching the ground: z = half height, and rests flat there. */
    CHECK(fabs(r.placing_pose.position[2] - 0.015) < 1e-12);
    CHECK(fabs(r.final_pose.position[0] - 0.25) < 1e-3);
    CHECK(fabs(r.final_pose.position[1] - 0.25) < 1e-3);
    CHECK(fabs(r.final_pose.position[2] - 0.015) < 1e-3);
    CHECK(fabs(r.final_pose.orientation_xyzw[3]) > 0.999);
    CHECK(r.steps_controlled >= 1);
    CHECK(r.final_contacts >= 1);
    /* The same drop twice gives the same result, bit for bit. */
    drystack_drop_result again;
    CHECK_STATUS(drystack_drop(rock, NULL, 0.25, 0.25, NULL, &again), DRYSTACK_OK);
    /* Field by field: the padding after the last field is never written. */
    CHECK(memcmp(&r.placing_pose, &again.placing_pose, sizeof r.placing_pose) == 0);
    CHECK(memcmp(&r.pose_after_controlled, &again.pose_after_controlled, sizeof r.placing_pose) == 0);
    CHECK(memcmp(&r.final_pose, &again.final_pose, sizeof r.final_pose) == 0);
    CHECK(r.steps_controlled == again.steps_controlled && r.steps_free == again.steps_free);
    CHECK(r.final_contacts == again.final_contacts);
    /* In the fast physics the box rests at the same place, to a millimetre. */
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_physics(cfg, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);
    drystack_drop_result fast;
    CHECK_STATUS(drystack_drop(rock, cfg, 0.25, 0.25, NULL, &fast), DRYSTACK_OK);
    CHECK(fast.truncated == 0);
    CHECK(fabs(fast.final_pose.position[2] - r.final_pose.position[2]) < 1e-3);
    /* One rule for a blow-up or a time limit: an outcome, DRYSTACK_OK with
     * truncated = 1. Dropped from 2 m with a 0.05 s limit it cannot settle. */
    CHECK_STATUS(drystack_env_config_set_place_time_limit(cfg, 0.05), DRYSTACK_OK);
    double high = 2.0;
    drystack_drop_result cut;
    CHECK_STATUS(drystack_drop(rock, cfg, 0.25, 0.25, &high, &cut), DRYSTACK_OK);
    CHECK(cut.truncated == 1);
    CHECK(cut.final_pose.position[2] == 0.0);
    drystack_env_config_free(cfg);
    drystack_rock_free(rock);
}

int main(void) {
    test_version();
    test_status_strings();
    test_drop_errors();
    test_drop_box();
    return finish("test_basic");
}
