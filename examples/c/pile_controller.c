/* A pile of scanned stones on a scanned site, through the C ABI, end to end:
 * the controller reads its site's ground scan and its stones' scans, and at
 * each step asks the planner which stone of the pile goes next, on which
 * face and where (drystack_scene_plan_pile). The robot places it with an
 * error of its own; the controller measures where every stone came to rest
 * and corrects its scene to that before it plans the next one.
 *
 * The "site" is a second scene standing for the real world, on the same
 * ground: the robot releases the stone there off by a Gaussian error (4 mm
 * per axis, 2° of yaw) and the physics lets it settle; the controller's
 * "scanner" reads the poses back with 1 mm of noise.
 *
 *   cc pile_controller.c -ldrystack -lm -o pile_controller
 *   ./pile_controller GROUND.ply STONE.ply [STONE.ply ...]
 */
#include "drystack.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const double PI = 3.14159265358979323846;
static const double SIGMA_POSITION = 0.004, SIGMA_YAW = 2.0 * PI / 180.0, SIGMA_SCANNER = 0.001;
enum { MAX_STONES = 32 };

static void ok(drystack_status s, const char* what) {
    if (s != DRYSTACK_OK) {
        fprintf(stderr, "%s: %s: %s\n", what, drystack_status_str(s), drystack_last_error());
        exit(1);
    }
}

/* A standard normal draw (xorshift64 and Box-Muller): the robot's own dice. */
static uint64_t state = 0x2545F4914F6CDD1Dull;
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
    if (argc < 3 || argc - 2 > MAX_STONES) {
        fprintf(stderr, "usage: %s GROUND_SCAN STONE_SCAN... (1 to %d stones)\n", argv[0], MAX_STONES);
        return 2;
    }
    const int n = argc - 2;

    /* The site: 1.7 × 0.8 m at the scale of stones up to 0.65 m across, on
     * the scanned ground, laid as the command line lays it. */
    const double W = 1.7, D = 0.8, wall_height = 0.25;
    double pixel = 0.0, max_z = 0.0, bounds[6];
    size_t rows = 0, cols = 0;
    ok(drystack_site_for_stones(W, D, 0.65, 32, &pixel, &rows, &cols, &max_z), "site");
    drystack_env_config* cfg = NULL;
    ok(drystack_env_config_new(&cfg), "config");
    ok(drystack_env_config_set_ground_file(cfg, argv[1], "auto", 0.0, 1, bounds), argv[1]);
    /* Heights are observed up to the ground's top plus the wall and a stone. */
    ok(drystack_env_config_set_site(cfg, pixel, rows, cols, 32, bounds[5] + wall_height + 0.65), "site");
    printf("ground %s: %.3f × %.3f m, up to %.3f m\n", argv[1], bounds[3] - bounds[0], bounds[4] - bounds[1],
           bounds[5]);
    drystack_scene* world = NULL;
    ok(drystack_scene_new(cfg, &world), "the site");
    /* The controller knows its robot's error; its scene holds the model. */
    ok(drystack_env_config_set_placement_noise(cfg, SIGMA_POSITION, SIGMA_YAW, 0.0), "placement noise");
    drystack_scene* model = NULL;
    ok(drystack_scene_new(cfg, &model), "the controller's scene");
    drystack_env_config_free(cfg);
    const double goal[4] = {0.35, 0.32, 1.15, 0.48};
    ok(drystack_scene_set_goal(model, goal[0], goal[1], goal[2], goal[3]), "goal");
    ok(drystack_scene_set_goal(world, goal[0], goal[1], goal[2], goal[3]), "goal");

    drystack_rock* pile[MAX_STONES];
    for (int k = 0; k < n; ++k) ok(drystack_rock_from_file(argv[k + 2], "auto", 2700.0, 0.6, &pile[k]), argv[k + 2]);
    drystack_planner_config* planner = NULL;
    ok(drystack_planner_config_new(&planner), "planner");
    ok(drystack_planner_config_set_candidates(planner, 2), "candidates");
    ok(drystack_planner_config_set_yaws(planner, 4), "yaws");
    ok(drystack_planner_config_set_physics(planner, DRYSTACK_PHYSICS_FAST), "trial physics");

    /* left[0..n_left]: the pile's stones not yet placed, by their index in argv. */
    int left[MAX_STONES], order[MAX_STONES], n_left = n, placed = 0;
    for (int k = 0; k < n; ++k) left[k] = k;
    printf("%2s %-24s %5s %6s %9s %8s\n", "k", "stone", "face", "yaw °", "error mm", "IoU");
    while (n_left > 0) {
        const drystack_rock* hand[MAX_STONES];
        for (int k = 0; k < n_left; ++k) hand[k] = pile[left[k]];
        drystack_placement plan;
        uint32_t face = 0;
        ok(drystack_scene_plan_pile(model, hand, (size_t)n_left, 2, 2, planner, &plan, &face, NULL), "plan");
        const int stone = left[plan.rock];
        left[plan.rock] = left[--n_left];

        /* The robot releases the stone off by its error, a little above. */
        drystack_pose release = plan.pose, rest;
        const double dx = SIGMA_POSITION * normal(), dy = SIGMA_POSITION * normal();
        release.position[0] += dx;
        release.position[1] += dy;
        release.position[2] += 0.005;
        turn(release.orientation_xyzw, SIGMA_YAW * normal());
        if (drystack_scene_settle_rock(world, pile[stone], &release, &rest) != DRYSTACK_OK) {
            printf("%2d %-24s could not be placed: %s\n", placed, argv[stone + 2], drystack_last_error());
            continue;
        }
        order[placed++] = stone;

        /* The scanner measures every stone (the new one may have moved
         * others) and the controller's scene takes what it measured. */
        uint32_t count = 0;
        ok(drystack_scene_rock_count(world, &count), "count");
        ok(drystack_scene_add_rock(model, pile[stone], &rest), "add the placed stone");
        for (uint32_t j = 0; j < count; ++j) {
            drystack_pose measured;
            ok(drystack_scene_rock_pose(world, j, &measured), "measure");
            measured.position[0] += SIGMA_SCANNER * normal();
            measured.position[1] += SIGMA_SCANNER * normal();
            /* A measurement the scene cannot accept (a stone inside another
             * by the scanner's error) keeps the previous pose. */
            if (drystack_scene_set_rock_pose(model, j, &measured) != DRYSTACK_OK)
                fprintf(stderr, "stone %u: measured pose refused: %s\n", j, drystack_last_error());
        }
        double iou = 0.0;
        ok(drystack_scene_iou(world, &iou), "iou");
        printf("%2d %-24s %5u %6.1f %9.1f %8.4f\n", placed - 1, argv[stone + 2], face, plan.yaw * 180.0 / PI,
               1000.0 * sqrt(dx * dx + dy * dy), iou);
    }
    printf("pile_controller: %d of %d stones placed, in the order", placed, n);
    for (int k = 0; k < placed; ++k) printf(" %d", order[k]);
    printf("\n");
    for (int k = 0; k < n; ++k) drystack_rock_free(pile[k]);
    drystack_planner_config_free(planner);
    drystack_scene_free(model);
    drystack_scene_free(world);
    return placed == n ? 0 : 1;
}
