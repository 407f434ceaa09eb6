/* Built against ffi-tests/abi2/drystack.h, the header of C ABI 2 as it was
 * released, and run against the library of this build, which has gained
 * options since: a program of an older release keeps working unchanged.
 * It uses every kind of handle: configurations, an environment, a policy,
 * rocks and a scene. */
#include "drystack.h"
#include "check.h"

#include <math.h>

int main(void) {
    CHECK(DRYSTACK_ABI_VERSION == 2);
    CHECK(drystack_abi_version() == DRYSTACK_ABI_VERSION);

    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_episode_length(cfg, 3), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_physics(cfg, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_config_set_goal_ratio(cfg, 2.0), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_env* env = NULL;
    CHECK_STATUS(drystack_env_new(cfg, &env), DRYSTACK_OK);
    CHECK_STATUS(drystack_env_reset(env, 8), DRYSTACK_OK);
    drystack_policy* policy = NULL;
    CHECK_STATUS(drystack_policy_new("cross-correlation", 0, &policy), DRYSTACK_OK);
    static float overhead[128 * 128], goal[128 * 128], object[32 * 32];
    drystack_step_result r;
    for (int t = 1; t <= 3; ++t) {
        CHECK_STATUS(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32), DRYSTACK_OK);
        uint32_t action = 0;
        drystack_pose pose;
        CHECK_STATUS(drystack_policy_propose(policy, overhead, 128, 128, goal, object, 32, 1.0 / 256.0, &pose, &action),
                     DRYSTACK_OK);
        CHECK_STATUS(drystack_env_step(env, action, &r), DRYSTACK_OK);
        CHECK(r.t == (uint32_t)t && r.iou > 0.0);
    }
    CHECK(r.terminated == 1);

    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_standard(5003, &rock), DRYSTACK_OK);
    drystack_drop_result d;
    CHECK_STATUS(drystack_drop(rock, cfg, 0.25, 0.25, NULL, &d), DRYSTACK_OK);
    CHECK(d.truncated == 0 && d.final_pose.position[2] > 0.0);

    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(cfg, &scene), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_set_goal(scene, 0.15, 0.15, 0.35, 0.35), DRYSTACK_OK);
    drystack_planner_config* planner = NULL;
    CHECK_STATUS(drystack_planner_config_new(&planner), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(planner, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(planner, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_proposer(planner, DRYSTACK_PROPOSER_CROSS_CORRELATION), DRYSTACK_OK);
    const drystack_rock* hand[1] = {rock};
    drystack_placement pl;
    CHECK_STATUS(drystack_scene_plan(scene, hand, 1, planner, &pl), DRYSTACK_OK);
    CHECK(pl.truncated == 0 && pl.proposals >= 1 && pl.proposals <= 4 && isfinite(pl.predicted_iou));
    CHECK_STATUS(drystack_scene_add_rock(scene, rock, &pl.predicted_rest), DRYSTACK_OK);
    uint32_t count = 0;
    CHECK_STATUS(drystack_scene_rock_count(scene, &count), DRYSTACK_OK);
    CHECK(count == 1);

    drystack_planner_config_free(planner);
    drystack_scene_free(scene);
    drystack_rock_free(rock);
    drystack_policy_free(policy);
    drystack_env_free(env);
    drystack_env_config_free(cfg);
    return finish("test_abi2");
}
