// A controller that plans each placement by simulation in its own scene
// (C++17, include/drystack.hpp): it asks where the rock in its gripper
// should go (position and yaw, physics-checked), "places" it, and adds the
// rock at the resting pose it measures (here: the one the plan predicts).
// Usage: scene_planner [ROCKS [PLANNER]]   PLANNER: lookahead (default) or lookahead-learned
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "drystack.hpp"

int main(int argc, char** argv) {
    const int rocks = argc > 1 ? std::atoi(argv[1]) : 4;
    try {
        drystack::Scene scene;
        scene.set_goal(0.15, 0.10, 0.30, 0.35);  // m, on the ground
        const drystack::PlannerConfig config(argc > 2 ? argv[2] : "lookahead");
        std::printf("%3s %8s %8s %8s %7s %7s %7s %10s\n", "t", "x", "y", "z", "yaw", "IoU_t", "AD_t", "proposals");
        for (int t = 0; t < rocks; ++t) {
            drystack::Rock rock = drystack::Rock::standard(5000 + 37 * t);  // the scanned rock in the gripper
            drystack_placement p = scene.plan({&rock}, config);
            // ... the robot releases the rock at p.pose, then measures where it rests ...
            scene.add_rock(rock, p.predicted_rest);
            std::printf("%3d %8.4f %8.4f %8.4f %7.3f %7.4f %7.4f %10u\n", t + 1, p.pose.position[0],
                        p.pose.position[1], p.pose.position[2], p.yaw, p.predicted_iou, p.predicted_ad,
                        p.proposals);
        }
        std::printf("scene holds %u rocks\n", scene.rock_count());
        // The scene refuses what cannot be: the first rock again, where it already is.
        drystack_pose first = scene.rock_pose(0);
        try {
            scene.add_rock(drystack::Rock::standard(5000), first);
        } catch (const drystack::Error& e) {
            std::printf("a rock inside another is refused: %s\n", e.what());
        }
        // A scene without a goal cannot plan: the error carries the status.
        drystack::Scene empty;
        drystack::Rock rock = drystack::Rock::standard(1);
        try {
            empty.plan({&rock}, config);
        } catch (const drystack::Error& e) {
            std::printf("planning without a goal throws: %s\n", e.what());
        }
    } catch (const drystack::Error& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
