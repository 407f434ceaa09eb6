/* A controller's physics-checked planning through the C ABI: it keeps a
 * scene of the rocks it has built (meshes and resting poses), sets its goal
 * in metres, and asks where to place the rock in its gripper; it then adds
 * the rock where the plan predicts it rests, as a robot would add the pose
 * it measures. Checks the answers' sense (inside the goal, at a planned
 * yaw, the fill growing), determinism, the choice among scanned rocks, and
 * every refusal. "quick" as the first argument: fewer, cheaper plans (the
 * valgrind pass). */
#include "drystack.h"
#include "check.h"

#include <math.h>

static const double PI = 3.14159265358979323846;
static const double X0 = 0.15, Y0 = 0.10, X1 = 0.30, Y1 = 0.35;

static int inside_goal(const drystack_pose* p) {
    /* The centre of mass lies over the goal, give or take a rock's radius. */
    const double r = 0.0625;
    return p->position[0] > X0 - r && p->position[0] < X1 + r && p->position[1] > Y0 - r &&
           p->position[1] < Y1 + r;
}

/* Field by field: the struct's padding bytes carry no value. */
static int same_pose(const drystack_pose* a, const drystack_pose* b) {
    return memcmp(a->position, b->position, sizeof a->position) == 0 &&
           memcmp(a->orientation_xyzw, b->orientation_xyzw, sizeof a->orientation_xyzw) == 0;
}
static int same_placement(const drystack_placement* a, const drystack_placement* b) {
    return a->rock == b->rock && same_pose(&a->pose, &b->pose) && a->yaw == b->yaw && a->action == b->action &&
           same_pose(&a->predicted_rest, &b->predicted_rest) && a->predicted_iou == b->predicted_iou &&
           a->predicted_ad == b->predicted_ad && a->score == b->score && a->proposals == b->proposals && a->truncated == b->truncated;
}

int main(int argc, char** argv) {
    const int quick = argc > 1 && strcmp(argv[1], "quick") == 0;
    const int n_rocks = quick ? 2 : 5;
    drystack_rock* rocks[6] = {NULL};
    for (int k = 0; k < 6; ++k) CHECK_STATUS(drystack_rock_standard(5000 + 97 * k, &rocks[k]), DRYSTACK_OK);

    drystack_scene* scene = NULL;
    CHECK_STATUS(drystack_scene_new(NULL, &scene), DRYSTACK_OK);
    const uint32_t k_cand = quick ? 2 : 4, n_yaws = quick ? 1 : 4;
    drystack_planner_config* pc = NULL;
    CHECK_STATUS(drystack_planner_config_new(&pc), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(pc, k_cand), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(pc, n_yaws), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_depth(pc, quick ? 0 : 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_seed(pc, 11), DRYSTACK_OK);
    const drystack_rock* in_hand[1] = {rocks[0]};
    drystack_placement pl;

    /* No goal yet: the call is refused and the output untouched. */
    memset(&pl, 0xA5, sizeof pl);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, pc, &pl), DRYSTACK_ERR_STATE);
    CHECK(strstr(drystack_last_error(), "goal") != NULL);
    CHECK(((unsigned char*)&pl)[0] == 0xA5);
    /* Goals off the map, NaN or empty. */
    CHECK_STATUS(drystack_scene_set_goal(scene, -0.1, Y0, X1, Y1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_goal(scene, X0, Y0, 0.6, Y1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_goal(scene, X0, NAN, X1, Y1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_goal(scene, X1, Y0, X0, Y1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_goal(scene, X0, Y0, X0, Y1), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, pc, &pl), DRYSTACK_ERR_STATE);
    CHECK_STATUS(drystack_scene_set_goal(scene, X0, Y0, X1, Y1), DRYSTACK_OK);

    /* Build a small wall: plan, then add the rock where the plan says it rests. */
    double last_iou = 0.0;
    drystack_pose first_rest;
    for (int k = 0; k < n_rocks; ++k) {
        const drystack_rock* hand[1] = {rocks[k]};
        CHECK_STATUS(drystack_scene_plan(scene, hand, 1, pc, &pl), DRYSTACK_OK);
        CHECK(pl.rock == 0);
        CHECK(pl.proposals >= 1 && pl.proposals <= k_cand * n_yaws);
        CHECK(pl.action < 97 * 97);
        CHECK(inside_goal(&pl.pose) && inside_goal(&pl.predicted_rest));
        /* The yaw is one of the n evenly spaced ones, and the pose turns by it about z. */
        double step = 2.0 * PI / n_yaws, turns = pl.yaw / step;
        CHECK(fabs(turns - round(turns)) < 1e-9 && pl.yaw >= 0.0 && pl.yaw < 2.0 * PI);
        CHECK(fabs(pl.pose.orientation_xyzw[2] - sin(pl.yaw / 2)) < 1e-12);
        CHECK(fabs(pl.pose.orientation_xyzw[3] - cos(pl.yaw / 2)) < 1e-12);
        /* It rests above the ground and below the map's top (0.375 m). */
        CHECK(pl.predicted_rest.position[2] > 0.0 && pl.predicted_rest.position[2] < 0.375);
        CHECK(pl.predicted_iou > last_iou && pl.predicted_iou < 1.0);
        CHECK(pl.predicted_ad > 0.0 && pl.predicted_ad <= 1.0);
        CHECK(isfinite(pl.score));
        last_iou = pl.predicted_iou;
        /* Asking again gives the same answer, bit for bit, and the scene did not change. */
        drystack_placement again;
        CHECK_STATUS(drystack_scene_plan(scene, hand, 1, pc, &again), DRYSTACK_OK);
        CHECK(same_placement(&pl, &again));
        uint32_t count = 99;
        CHECK_STATUS(drystack_scene_rock_count(scene, &count), DRYSTACK_OK);
        CHECK(count == (uint32_t)k);
        CHECK_STATUS(drystack_scene_add_rock(scene, rocks[k], &pl.predicted_rest), DRYSTACK_OK);
        if (k == 0) first_rest = pl.predicted_rest;
    }
    /* The scene gives back each rock's pose as added. */
    drystack_pose back;
    CHECK_STATUS(drystack_scene_rock_pose(scene, 0, &back), DRYSTACK_OK);
    CHECK(memcmp(&back, &first_rest, sizeof back) == 0);
    CHECK_STATUS(drystack_scene_rock_pose(scene, (uint32_t)n_rocks, &back), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK_STATUS(drystack_scene_rock_pose(scene, 0, NULL), DRYSTACK_ERR_NULL_POINTER);
    printf("scene: %d rocks built, IoU %.4f\n", n_rocks, last_iou);

    /* Choosing among the scanned rocks: the answer names one of them. */
    const drystack_rock* pile[3] = {rocks[n_rocks], rocks[(n_rocks + 1) % 6], rocks[0]};
    CHECK_STATUS(drystack_planner_config_set_choose_rock(pc, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan(scene, pile, 3, pc, &pl), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_choose_rock(pc, 0), DRYSTACK_OK);
    CHECK(pl.rock < 3);
    CHECK(pl.proposals >= 3 && pl.proposals <= 3 * k_cand * n_yaws);
    CHECK(pl.predicted_iou > last_iou);
    printf("scene: chose rock %u of 3 (IoU %.4f)\n", pl.rock, pl.predicted_iou);

    /* The shipped network proposes instead of the baseline. */
    CHECK_STATUS(drystack_planner_config_set_proposer(pc, DRYSTACK_PROPOSER_LEARNED), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, pc, &pl), DRYSTACK_OK);
    CHECK(pl.proposals >= 1 && inside_goal(&pl.pose) && pl.truncated == 0);
    CHECK_STATUS(drystack_planner_config_set_proposer(pc, DRYSTACK_PROPOSER_CROSS_CORRELATION), DRYSTACK_OK);

    /* Refusals: nothing written, nothing added. */
    memset(&pl, 0xA5, sizeof pl);
    drystack_pose bad = {{0.2, 0.2, 0.05}, {0.0, 0.0, 0.0, 1.0}};
    bad.position[1] = NAN;
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[1], &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    bad.position[1] = 0.2;
    bad.orientation_xyzw[3] = 0.9; /* not a unit quaternion */
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[1], &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[1], NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_add_rock(scene, NULL, &bad), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_add_rock(NULL, rocks[1], &bad), DRYSTACK_ERR_NULL_POINTER);
    /* What cannot be: off the map, under the ground, inside a rock already there. */
    drystack_pose off = {{0.9, 0.2, 0.05}, {0.0, 0.0, 0.0, 1.0}};
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[1], &off), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "outside the workspace") != NULL);
    drystack_pose under = {{0.1, 0.1, -0.5}, {0.0, 0.0, 0.0, 1.0}};
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[1], &under), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "below the ground") != NULL);
    drystack_pose twin = first_rest; /* rock 0 again, 3 mm above itself */
    twin.position[2] += 0.003;
    CHECK_STATUS(drystack_scene_add_rock(scene, rocks[0], &twin), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "inside rock 0") != NULL);
    printf("scene: refused: %s\n", drystack_last_error());
    /* Settled by simulation instead: the twin, released 10 cm above rock 0, comes to rest. */
    drystack_pose drop_pose = first_rest, rest;
    drop_pose.position[2] += 0.1;
    CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[0], &drop_pose, &rest), DRYSTACK_OK);
    CHECK(rest.position[2] > 0.0 && rest.position[2] < drop_pose.position[2]);
    uint32_t settled_count = 0;
    CHECK_STATUS(drystack_scene_rock_count(scene, &settled_count), DRYSTACK_OK);
    CHECK(settled_count == (uint32_t)n_rocks + 1);
    CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[0], &off, &rest), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[0], NULL, &rest), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_settle_rock(scene, rocks[0], &drop_pose, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_set_tolerance(scene, NAN), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_tolerance(scene, -0.001), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_set_tolerance(NULL, 0.01), DRYSTACK_ERR_NULL_POINTER);
    uint32_t count = 0;
    CHECK_STATUS(drystack_scene_rock_count(scene, &count), DRYSTACK_OK);
    CHECK(count == (uint32_t)n_rocks + 1); /* the settled twin */
    CHECK_STATUS(drystack_scene_rock_count(scene, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 0, pc, &pl), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_scene_plan(scene, NULL, 1, pc, &pl), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, pc, NULL), DRYSTACK_ERR_NULL_POINTER);
    const drystack_rock* holes[2] = {rocks[0], NULL};
    CHECK_STATUS(drystack_scene_plan(scene, holes, 2, pc, &pl), DRYSTACK_ERR_NULL_POINTER);
    CHECK(strstr(drystack_last_error(), "rocks[1]") != NULL);
    /* The setters refuse bad values and keep the old ones. */
    CHECK_STATUS(drystack_planner_config_set_candidates(pc, 0), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_yaws(pc, 5000), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_depth(pc, 65), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_proposer(pc, 7), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "proposer") != NULL);
    CHECK_STATUS(drystack_planner_config_set_score(pc, 1.0, 0.0, NAN), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_set_score(NULL, 1.0, 0.0, 0.5), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_planner_config_set_value_weight(pc, INFINITY), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "value") != NULL);
    CHECK_STATUS(drystack_planner_config_set_value_weight(NULL, 1.0), DRYSTACK_ERR_NULL_POINTER);
    /* A planner that adds the shipped network's value of each outcome plans
     * a placement like any other. */
    drystack_planner_config* valued = NULL;
    CHECK_STATUS(drystack_planner_config_new(&valued), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(valued, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(valued, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_value_weight(valued, 1.0), DRYSTACK_OK);
    drystack_placement vp;
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, valued, &vp), DRYSTACK_OK);
    CHECK(vp.proposals >= 1 && vp.proposals <= 4);
    drystack_planner_config_free(valued);
    /* The planner presets by name: lookahead-learned plans like any other
     * configuration; a policy over maps or an unknown name is refused,
     * naming the planners. */
    drystack_planner_config* preset = NULL;
    CHECK_STATUS(drystack_planner_config_new_preset("lookahead-learned", &preset), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(preset, 1), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(preset, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, preset, &vp), DRYSTACK_OK);
    /* Its two proposers (the network and cross-correlation), one position each per yaw. */
    CHECK(vp.proposals >= 2 && vp.proposals <= 4);
    drystack_planner_config_free(preset);
    preset = NULL;
    CHECK_STATUS(drystack_planner_config_new_preset("lookahead", &preset), DRYSTACK_OK);
    drystack_planner_config_free(preset);
    preset = NULL;
    CHECK_STATUS(drystack_planner_config_new_preset("cross-correlation", &preset), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "lookahead-learned") != NULL);
    CHECK(preset == NULL);
    CHECK_STATUS(drystack_planner_config_new_preset("no-such-planner", &preset), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_planner_config_new_preset(NULL, &preset), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_planner_config_new_preset("lookahead", NULL), DRYSTACK_ERR_NULL_POINTER);
    /* Too many proposals in all (k · n > 4096) is refused when planning. */
    drystack_planner_config* wide = NULL;
    CHECK_STATUS(drystack_planner_config_new(&wide), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_candidates(wide, 4096), DRYSTACK_OK);
    CHECK_STATUS(drystack_planner_config_set_yaws(wide, 2), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, wide, &pl), DRYSTACK_ERR_INVALID_ARGUMENT);
    drystack_planner_config_free(wide);
    CHECK(((unsigned char*)&pl)[sizeof pl - 1] == 0xA5 && ((unsigned char*)&pl)[0] == 0xA5);
    /* The refused setters left pc usable, within the proposals it allowed before. */
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, pc, &pl), DRYSTACK_OK);
    CHECK(pl.proposals >= 1 && pl.proposals <= k_cand * n_yaws);
    /* Handles of another type, or freed. */
    CHECK_STATUS(drystack_scene_plan((drystack_scene*)rocks[0], in_hand, 1, pc, &pl), DRYSTACK_ERR_HANDLE);
    CHECK_STATUS(drystack_scene_plan(scene, in_hand, 1, (const drystack_planner_config*)(const void*)scene, &pl),
                 DRYSTACK_ERR_HANDLE);
    const drystack_rock* not_rock[1] = {(const drystack_rock*)scene};
    CHECK_STATUS(drystack_scene_plan(scene, not_rock, 1, pc, &pl), DRYSTACK_ERR_HANDLE);
    drystack_scene* gone = NULL;
    CHECK_STATUS(drystack_scene_new(NULL, &gone), DRYSTACK_OK);
    drystack_scene_free(gone);
    CHECK_STATUS(drystack_scene_set_goal(gone, X0, Y0, X1, Y1), DRYSTACK_ERR_HANDLE);
    drystack_scene_free(gone); /* a double free does nothing */
    drystack_scene_free(NULL);
    drystack_env_config* cfg = NULL;
    CHECK_STATUS(drystack_env_config_new(&cfg), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_new(NULL, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_scene_new((const drystack_env_config*)(const void*)pc, &gone), DRYSTACK_ERR_HANDLE);

    /* The same goal planned with fast physics: a plan inside the goal, the
     * same answer twice. */
    CHECK_STATUS(drystack_env_config_set_physics(cfg, DRYSTACK_PHYSICS_FAST), DRYSTACK_OK);
    drystack_scene* fast = NULL;
    CHECK_STATUS(drystack_scene_new(cfg, &fast), DRYSTACK_OK);
    drystack_env_config_free(cfg);
    CHECK_STATUS(drystack_scene_set_goal(fast, X0, Y0, X1, Y1), DRYSTACK_OK);
    drystack_placement f1, f2;
    CHECK_STATUS(drystack_scene_plan(fast, in_hand, 1, pc, &f1), DRYSTACK_OK);
    CHECK_STATUS(drystack_scene_plan(fast, in_hand, 1, pc, &f2), DRYSTACK_OK);
    CHECK(same_placement(&f1, &f2));
    CHECK(inside_goal(&f1.predicted_rest) && f1.predicted_iou > 0);
    drystack_scene_free(fast);

    drystack_scene_free(scene);
    drystack_planner_config_free(pc);
    drystack_planner_config_free(NULL);
    for (int k = 0; k < 6; ++k) drystack_rock_free(rocks[k]);
    return finish("test_scene");
}
