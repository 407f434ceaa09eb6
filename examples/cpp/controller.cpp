// The controller loop of examples/c/controller.c in C++17, through the RAII
// wrapper include/drystack.hpp: a depth camera's point cloud and the
// scanned rock's mesh become maps, a policy plans, the rock is placed.
//
//   c++ -std=c++17 -I include examples/cpp/controller.cpp -L target/release
//       -ldrystack -Wl,-rpath,target/release -o controller_cpp
//   ./controller_cpp [policy] [rocks]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "drystack.hpp"

int main(int argc, char** argv) {
    const std::string policy_name = argc > 1 ? argv[1] : "learned";
    const unsigned rocks = argc > 2 ? static_cast<unsigned>(std::atoi(argv[2])) : 10;
    try {
        drystack::Env world(drystack::EnvConfig().episode_length(rocks));
        world.reset(1);
        drystack::Policy policy(policy_name, 1);
        std::printf("drystack %s C++ controller: %u rocks, policy %s\n", drystack_version(), rocks,
                    policy_name.c_str());
        std::printf("%3s %8s %28s %8s %8s\n", "t", "action", "placing pose x, y, z (m)", "IoU_t", "AD_t");
        const double p = drystack::kPixel;
        for (unsigned t = 1; t <= rocks; ++t) {
            const drystack::Maps seen = world.maps();  // the camera's depth image
            std::vector<double> cloud;
            cloud.reserve(3 * drystack::kSide * drystack::kSide);
            for (size_t i = 0; i < drystack::kSide; ++i)
                for (size_t j = 0; j < drystack::kSide; ++j) {
                    cloud.push_back((i + 1) * p);
                    cloud.push_back(j * p);
                    cloud.push_back(seen.overhead[i * drystack::kSide + j]);
                }
            const auto overhead = drystack::elevation_map(cloud, 0.5 * p, -0.5 * p, p, drystack::kSide,
                                                          drystack::kSide, DRYSTACK_EMPTY_FILL_LOWEST);
            const auto object = drystack::object_map(world.next_rock().mesh());  // the scanner
            const drystack::Plan plan = policy.propose(overhead, seen.goal, object);
            const drystack_step_result r = world.step_yaw(plan.action, plan.yaw());
            std::printf("%3u %8u (%8.4f, %8.4f, %8.4f) %8.4f %8.4f\n", t, plan.action, plan.pose.position[0],
                        plan.pose.position[1], plan.pose.position[2], r.iou, r.ad);
            if (r.terminated || r.truncated) break;
        }
        // A policy's decision carries the yaw to place at (0 for a policy of
        // the unrotated action space), and the environment steps with it.
        world.reset(2);
        const drystack::Maps seen = world.maps();
        const drystack::Decision d = policy.act(seen.overhead, seen.goal, seen.object);
        const drystack_step_result r = world.step_yaw(d.action, d.yaw);
        std::printf("decision: action %u at yaw %.4f rad, IoU_t %.4f\n", d.action, d.yaw, r.iou);
        // Errors are exceptions that carry the status and the message.
        try {
            world.step(99999);
        } catch (const drystack::Error& e) {
            std::printf("a bad step throws: %s (status %d)\n", e.what(), static_cast<int>(e.status()));
        }
    } catch (const drystack::Error& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
