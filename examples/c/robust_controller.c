/* The loop a robot runs, through the C ABI: a controller plans each stone in
 * its own scene for its robot's placement error (the "lookahead-robust"
 * planner, which scores every proposal over sampled errors), the robot
 * places it with an error of its own, and the controller measures where
 * every stone came to rest and corrects its scene to that before it plans
 * the next one (Johns et al. 2020 re-plan each stone the same way).
 *
 * The "site" here is a second scene standing for the real world: the robot
 * releases the stone there with a Gaussian error (8 mm per axis, 3° of yaw)
 * and the physics lets it settle; the controller's "scanner" reads the
 * poses back with 1 mm of noise.
 *
 *   cc robust_controller.c -ldrystack -lm -o robust_controller
 *   ./robust_controller [stones]
 */
#include "drystack.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const double PI = 3.14159265358979323846;
static const double SIGMA_POSITION = 0.008, SIGMA_YAW = 3.0 * PI / 180.0, SIGMA_SCANNER = 0.001;

static int ok(drystack_status s, const char* what) {
    if (s != DRYSTACK_OK) {
        fprintf(stderr, "%s: %s: %s\n", what, drystack_status_str(s), drystack_last_error());
        exit(1);
    }
    return 1;
}

/* A standard normal draw (xorshift64 and Box-Muller): the robot's own dice. */
static uint64_t state = 0x9E3779B97F4A7C15ull;
static double uniform(void) {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return ((state >> 11) + 0.5) / 9007199254740992.0;
}
static double normal(void) { return sqrt(-2.0 * log(uniform())) * cos(2.0 * PI * uniform()); }

/* q turned by `angle` about z first: (0, 0, sin a/2, cos a/2) · q. */
static void turn(double q[4], double angle) {
    const double s = sin(angle / 2), c = cos(angle / 2);
    const double x = q[0], y = q[1], z = q[2], w = q[3];
    q[0] = c * x - s * y;
    q[1] = c * y + s * x;
    q[2] = c * z + s * w;
    q[3] = c * w - s * z;
}

int main(int argc, char** argv) {
    const int stones = argc > 1 ? atoi(argv[1]) : 5;
    if (stones < 1 || stones > 30) {
        fprintf(stderr, "usage: %s [stones, 1 to 30]\n", argv[0]);
        return 2;
    }
    /* The controller knows its robot's error: its scene plans for it. */
    drystack_env_config* cfg = NULL;
    ok(drystack_env_config_new(&cfg), "config");
    ok(drystack_env_config_set_placement_noise(cfg, SIGMA_POSITION, SIGMA_YAW, 0.0), "placement noise");
    drystack_scene *model = NULL, *world = NULL;
    ok(drystack_scene_new(cfg, &model), "the controller's scene");
    ok(drystack_scene_new(NULL, &world), "the site");
    drystack_env_config_free(cfg);
    const double goal[4] = {0.15, 0.10, 0.30, 0.35};
    ok(drystack_scene_set_goal(model, goal[0], goal[1], goal[2], goal[3]), "goal");
    ok(drystack_scene_set_goal(world, goal[0], goal[1], goal[2], goal[3]), "goal");
    drystack_planner_config* planner = NULL;
    ok(drystack_planner_config_new_preset("lookahead-robust", &planner), "planner");
    /* A short demonstration: fewer proposals than the preset's. */
    ok(drystack_planner_config_set_candidates(planner, 2), "candidates");
    ok(drystack_planner_config_set_yaws(planner, 4), "yaws");

    printf("%2s %8s %8s %8s %10s %10s %8s\n", "k", "mean", "std", "error mm", "yaw err °", "miss mm", "IoU");
    for (int k = 0; k < stones; ++k) {
        drystack_rock* rock = NULL;
        ok(drystack_rock_standard(4950 + 37 * k, &rock), "rock");
        const drystack_rock* hand[1] = {rock};
        drystack_placement plan;
        ok(drystack_scene_plan(model, hand, 1, planner, &plan), "plan");
        drystack_spread spread;
        ok(drystack_scene_last_spread(model, &spread), "spread");

        /* The robot releases the stone off by its error, a little above. */
        drystack_pose release = plan.pose, rest;
        const double dx = SIGMA_POSITION * normal(), dy = SIGMA_POSITION * normal();
        const double dyaw = SIGMA_YAW * normal();
        release.position[0] += dx;
        release.position[1] += dy;
        release.position[2] += 0.005;
        turn(release.orientation_xyzw, dyaw);
        drystack_status s = drystack_scene_settle_rock(world, rock, &release, &rest);
        if (s != DRYSTACK_OK) {
            printf("%2d the stone could not be placed: %s\n", k, drystack_last_error());
            drystack_rock_free(rock);
            continue;
        }

        /* The scanner measures every stone (the new one may have moved the
         * others) and the controller's scene takes what it measured. */
        uint32_t n = 0;
        ok(drystack_scene_rock_count(world, &n), "count");
        ok(drystack_scene_add_rock(model, rock, &rest), "add the placed stone");
        for (uint32_t j = 0; j < n; ++j) {
            drystack_pose measured;
            ok(drystack_scene_rock_pose(world, j, &measured), "measure");
            measured.position[0] += SIGMA_SCANNER * normal();
            measured.position[1] += SIGMA_SCANNER * normal();
            /* A measurement the scene cannot accept (a stone inside another
             * by the scanner's error) keeps the previous pose. */
            if (drystack_scene_set_rock_pose(model, j, &measured) != DRYSTACK_OK)
                fprintf(stderr, "stone %u: measured pose refused: %s\n", j, drystack_last_error());
        }
        double miss = 0.0, iou = 0.0;
        for (int a = 0; a < 3; ++a) miss += pow(rest.position[a] - plan.predicted_rest.position[a], 2);
        ok(drystack_scene_iou(world, &iou), "iou");
        printf("%2d %8.4f %8.4f %8.1f %10.2f %10.1f %8.4f\n", k, spread.mean, spread.std,
               1000.0 * sqrt(dx * dx + dy * dy), dyaw * 180.0 / PI, 1000.0 * sqrt(miss), iou);
        drystack_rock_free(rock);
    }
    uint32_t built = 0;
    ok(drystack_scene_rock_count(model, &built), "count");
    printf("robust_controller: %u stones placed under error and corrected\n", built);
    drystack_planner_config_free(planner);
    drystack_scene_free(model);
    drystack_scene_free(world);
    return 0;
}
