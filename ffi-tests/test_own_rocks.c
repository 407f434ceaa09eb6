/* An environment over the caller's own rocks through the C ABI: a folder of
 * OBJ + URDF files, or rock handles; malformed files name file and line. */
#define _POSIX_C_SOURCE 200809L
#include "drystack.h"
#include "check.h"

#include <stdio.h>
#include <sys/stat.h>

static const char* DIR_OK = "target/drystack-ffi-own-rocks";
static const char* DIR_BAD = "target/drystack-ffi-bad-rocks";

static void run_episode(drystack_env* env, int steps) {
    CHECK_STATUS(drystack_env_reset(env, 4), DRYSTACK_OK);
    drystack_step_result r;
    for (int t = 0; t < steps; ++t) CHECK_STATUS(drystack_env_step(env, 97 * 40 + 40 + t, &r), DRYSTACK_OK);
    CHECK(r.terminated == 1);
    CHECK(r.t == (uint32_t)steps);
}

int main(void) {
    mkdir("target", 0755);
    mkdir(DIR_OK, 0755);
    mkdir(DIR_BAD, 0755);
    drystack_rock* rocks[3] = {NULL, NULL, NULL};
    char path[256];
    for (int k = 0; k < 3; ++k) {
        CHECK_STATUS(drystack_rock_generate(0.5 + 0.2 * k, 3, 0.0625, 100 + k, &rocks[k]), DRYSTACK_OK);
        snprintf(path, sizeof path, "%s/lab_%d.obj", DIR_OK, k);
        CHECK_STATUS(drystack_rock_write_obj(rocks[k], path), DRYSTACK_OK);
        char mesh[32];
        snprintf(mesh, sizeof mesh, "lab_%d.obj", k);
        snprintf(path, sizeof path, "%s/lab_%d.urdf", DIR_OK, k);
        CHECK_STATUS(drystack_rock_write_urdf(rocks[k], path, mesh), DRYSTACK_OK);
    }
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 3), DRYSTACK_OK);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new_from_dir(cfg, DIR_OK, &env), DRYSTACK_OK);
    run_episode(env, 3);
    drystack_env_free(env);
    env = NULL;
    CHECK_STATUS(drystack_env_new_from_rocks(cfg, (const drystack_rock* const*)rocks, 3, &env), DRYSTACK_OK);
    /* A URDF naming the malformed mesh below. */
    snprintf(path, sizeof path, "%s/broken.urdf", DIR_BAD);
    CHECK_STATUS(drystack_rock_write_urdf(rocks[0], path, "broken.obj"), DRYSTACK_OK);
    for (int k = 0; k < 3; ++k) drystack_rock_free(rocks[k]); /* the environment holds copies */
    run_episode(env, 3);
    drystack_env_free(env);

    /* A malformed OBJ: a vertex with two coordinates on line 3. */
    snprintf(path, sizeof path, "%s/broken.obj", DIR_BAD);
    FILE* f = fopen(path, "w");
    CHECK(f != NULL);
    fputs("# broken\nv 0 0 0\nv 1 2\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", f);
    fclose(f);
    env = NULL;
    CHECK_STATUS(drystack_env_new_from_dir(cfg, DIR_BAD, &env), DRYSTACK_ERR_PARSE);
    CHECK(strstr(drystack_last_error(), "broken.obj:3") != NULL);
    CHECK(env == NULL);
    CHECK_STATUS(drystack_env_new_from_dir(cfg, "target/no-such-rocks", &env), DRYSTACK_ERR_IO);
    CHECK(strstr(drystack_last_error(), "no-such-rocks") != NULL);
    CHECK_STATUS(drystack_env_new_from_dir(cfg, NULL, &env), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_env_new_from_dir(cfg, DIR_OK, NULL), DRYSTACK_ERR_NULL_POINTER);
    const drystack_rock* none[2] = {NULL, NULL};
    CHECK_STATUS(drystack_env_new_from_rocks(cfg, none, 2, &env), DRYSTACK_ERR_NULL_POINTER);
    CHECK(strstr(drystack_last_error(), "rocks[0]") != NULL);
    CHECK_STATUS(drystack_env_new_from_rocks(cfg, none, 0, &env), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env_config_free(cfg);
    return finish("test_own_rocks");
}
