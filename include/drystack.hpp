// drystack for C++17: a header-only wrapper over the C ABI (drystack.h).
//
// Owning handles free themselves (move-only), and every failing call throws
// drystack::Error, which carries the status and drystack_last_error()'s
// message. Maps are std::vector<float>, row-major, rows along x, metres.
// Like the C handles, each object is used from one thread at a time.
#ifndef DRYSTACK_HPP
#define DRYSTACK_HPP

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "drystack.h"

namespace drystack {

// A failed call: its status and the library's message.
class Error : public std::runtime_error {
   public:
    Error(drystack_status status, const std::string& what)
        : std::runtime_error(what + ": " + drystack_status_str(status) + ": " + drystack_last_error()),
          status_(status) {}
    drystack_status status() const noexcept { return status_; }

   private:
    drystack_status status_;
};

// Throws Error unless `st` is DRYSTACK_OK.
inline void check(drystack_status st, const char* what) {
    if (st != DRYSTACK_OK) throw Error(st, what);
}

// The library's version, "MAJOR.MINOR.PATCH".
inline std::string version() { return drystack_version(); }

// The C ABI version of the library loaded (DRYSTACK_ABI_VERSION of its header).
inline uint32_t abi_version() { return drystack_abi_version(); }

// Keeps freed memory for reuse (see drystack_retain_freed_memory); true
// where the C library has such settings (glibc).
inline bool retain_freed_memory() {
    int32_t applied = 0;
    check(drystack_retain_freed_memory(&applied), "drystack_retain_freed_memory");
    return applied != 0;
}

namespace detail {
template <typename T, void (*Free)(T*)>
struct Deleter {
    void operator()(T* p) const noexcept { Free(p); }
};
template <typename T, void (*Free)(T*)>
using Handle = std::unique_ptr<T, Deleter<T, Free>>;
}  // namespace detail

// The thesis's map sizes and pixel.
constexpr size_t kSide = 128;
constexpr size_t kObjectSide = 32;
constexpr double kPixel = 1.0 / 256.0;

// A triangle mesh: x y z per vertex (m), three indices per triangle.
struct Mesh {
    std::vector<double> vertices;
    std::vector<uint32_t> triangles;
};

// A site's scale (drystack_env_config_set_site): pixel side (m), overhead
// rows (x) and columns (y), object-map side (px), highest height (m).
struct Site {
    double pixel = 1.0 / 256.0;
    size_t rows = 128, cols = 128, object_pixels = 32;
    double max_z = 0.375;
    // The site of width × depth m seeing stones up to `stone` m across.
    static Site for_stones(double width, double depth, double stone, size_t object_pixels = 32) {
        Site s;
        s.object_pixels = object_pixels;
        check(drystack_site_for_stones(width, depth, stone, object_pixels, &s.pixel, &s.rows, &s.cols, &s.max_z),
              "drystack_site_for_stones");
        return s;
    }
};

// An environment configuration (the thesis's evaluation setting until a
// setter changes it); the environments and scenes made from it copy it.
// Setters return *this, so they chain: EnvConfig().episode_length(10).physics(DRYSTACK_PHYSICS_FAST).
class EnvConfig {
   public:
    EnvConfig() {
        drystack_env_config* c = nullptr;
        check(drystack_env_config_new(&c), "drystack_env_config_new");
        h_.reset(c);
    }
    EnvConfig& episode_length(uint32_t rocks) {
        check(drystack_env_config_set_episode_length(h_.get(), rocks), "drystack_env_config_set_episode_length");
        return *this;
    }
    EnvConfig& time_step(double seconds) {
        check(drystack_env_config_set_time_step(h_.get(), seconds), "drystack_env_config_set_time_step");
        return *this;
    }
    EnvConfig& goal_ratio(double ratio) {
        check(drystack_env_config_set_goal_ratio(h_.get(), ratio), "drystack_env_config_set_goal_ratio");
        return *this;
    }
    EnvConfig& reward_metric(drystack_metric metric) {
        check(drystack_env_config_set_reward_metric(h_.get(), metric), "drystack_env_config_set_reward_metric");
        return *this;
    }
    EnvConfig& reward_scale(double scale) {
        check(drystack_env_config_set_reward_scale(h_.get(), scale), "drystack_env_config_set_reward_scale");
        return *this;
    }
    EnvConfig& rocks(drystack_rocks rocks) {
        check(drystack_env_config_set_rocks(h_.get(), rocks), "drystack_env_config_set_rocks");
        return *this;
    }
    EnvConfig& solver_iterations(int32_t iterations) {
        check(drystack_env_config_set_solver_iterations(h_.get(), iterations),
              "drystack_env_config_set_solver_iterations");
        return *this;
    }
    EnvConfig& reference_heights(bool on) {
        check(drystack_env_config_set_reference_heights(h_.get(), on ? 1 : 0),
              "drystack_env_config_set_reference_heights");
        return *this;
    }
    EnvConfig& physics(drystack_physics mode) {
        check(drystack_env_config_set_physics(h_.get(), mode), "drystack_env_config_set_physics");
        return *this;
    }
    EnvConfig& place_time_limit(double seconds) {
        check(drystack_env_config_set_place_time_limit(h_.get(), seconds),
              "drystack_env_config_set_place_time_limit");
        return *this;
    }
    // A scanned ground (world frame, m) under the stones; an empty mesh removes it.
    EnvConfig& ground(const Mesh& m) {
        check(drystack_env_config_set_ground(h_.get(), m.vertices.data(), m.vertices.size() / 3,
                                             m.triangles.data(), m.triangles.size() / 3),
              "drystack_env_config_set_ground");
        return *this;
    }
    // A ground made from a point cloud of the site (x y z per point, m), in
    // cells of `cell` m; an empty cloud removes it.
    EnvConfig& ground_points(const std::vector<double>& points, double cell) {
        check(drystack_env_config_set_ground_points(h_.get(), points.data(), points.size() / 3, cell),
              "drystack_env_config_set_ground_points");
        return *this;
    }
    // A ground read from a scan file (a mesh with cell 0, a point cloud's height field of `cell` m
    // cells otherwise), laid as the command line lays it unless `lay` is false; returns its
    // bounding box (x, y, z low, then high; m).
    std::array<double, 6> ground_file(const std::string& path, const std::string& units = "auto", double cell = 0.0,
                                      bool lay = true) {
        std::array<double, 6> bounds{};
        check(drystack_env_config_set_ground_file(h_.get(), path.c_str(), units.c_str(), cell, lay ? 1 : 0,
                                                  bounds.data()),
              "drystack_env_config_set_ground_file");
        return bounds;
    }
    // A robot's placement error: σ of the position per horizontal axis (m),
    // of the yaw and of a tilt (rad); all zero places exactly.
    EnvConfig& placement_noise(double position_m, double yaw_rad, double tilt_rad = 0.0) {
        check(drystack_env_config_set_placement_noise(h_.get(), position_m, yaw_rad, tilt_rad),
              "drystack_env_config_set_placement_noise");
        return *this;
    }
    EnvConfig& site(const Site& s) {
        check(drystack_env_config_set_site(h_.get(), s.pixel, s.rows, s.cols, s.object_pixels, s.max_z),
              "drystack_env_config_set_site");
        return *this;
    }
    const drystack_env_config* get() const noexcept { return h_.get(); }

   private:
    detail::Handle<drystack_env_config, drystack_env_config_free> h_;
};

// The planner's settings for Scene::plan (the library's defaults, or a named
// planner's, until a setter changes them).
class PlannerConfig {
   public:
    PlannerConfig() {
        drystack_planner_config* c = nullptr;
        check(drystack_planner_config_new(&c), "drystack_planner_config_new");
        h_.reset(c);
    }
    // The settings of a planner by name: "lookahead", "lookahead-learned" or
    // "lookahead-robust".
    explicit PlannerConfig(const char* preset) {
        drystack_planner_config* c = nullptr;
        check(drystack_planner_config_new_preset(preset, &c), "drystack_planner_config_new_preset");
        h_.reset(c);
    }
    PlannerConfig& candidates(uint32_t k) {
        check(drystack_planner_config_set_candidates(h_.get(), k), "drystack_planner_config_set_candidates");
        return *this;
    }
    PlannerConfig& yaws(uint32_t n) {
        check(drystack_planner_config_set_yaws(h_.get(), n), "drystack_planner_config_set_yaws");
        return *this;
    }
    PlannerConfig& depth(uint32_t rocks) {
        check(drystack_planner_config_set_depth(h_.get(), rocks), "drystack_planner_config_set_depth");
        return *this;
    }
    PlannerConfig& proposer(drystack_proposer p) {
        check(drystack_planner_config_set_proposer(h_.get(), p), "drystack_planner_config_set_proposer");
        return *this;
    }
    PlannerConfig& choose_rock(bool on) {
        check(drystack_planner_config_set_choose_rock(h_.get(), on ? 1 : 0), "drystack_planner_config_set_choose_rock");
        return *this;
    }
    PlannerConfig& score(double iou_weight, double diou_weight, double ad_weight) {
        check(drystack_planner_config_set_score(h_.get(), iou_weight, diou_weight, ad_weight),
              "drystack_planner_config_set_score");
        return *this;
    }
    PlannerConfig& value_weight(double weight) {
        check(drystack_planner_config_set_value_weight(h_.get(), weight), "drystack_planner_config_set_value_weight");
        return *this;
    }
    PlannerConfig& seed(uint64_t seed) {
        check(drystack_planner_config_set_seed(h_.get(), seed), "drystack_planner_config_set_seed");
        return *this;
    }
    // Each proposal over `samples` sampled placement errors, scored mean − risk·std.
    PlannerConfig& robust(uint32_t samples, double risk) {
        check(drystack_planner_config_set_robust(h_.get(), samples, risk), "drystack_planner_config_set_robust");
        return *this;
    }
    // The planner's own placement-error model (instead of the scene's).
    PlannerConfig& noise(double position_m, double yaw_rad, double tilt_rad = 0.0) {
        check(drystack_planner_config_set_noise(h_.get(), position_m, yaw_rad, tilt_rad),
              "drystack_planner_config_set_noise");
        return *this;
    }
    // Sample the scene's own placement-error model again.
    PlannerConfig& use_scene_noise() {
        check(drystack_planner_config_use_scene_noise(h_.get()), "drystack_planner_config_use_scene_noise");
        return *this;
    }
    // The trial placements' physics: -1 the scene's, or a drystack_physics value.
    PlannerConfig& physics(int32_t mode) {
        check(drystack_planner_config_set_physics(h_.get(), mode), "drystack_planner_config_set_physics");
        return *this;
    }
    // Only the `keep` best after `samples` errors go on to the rest.
    PlannerConfig& screening(uint32_t samples, uint32_t keep) {
        check(drystack_planner_config_set_screening(h_.get(), samples, keep),
              "drystack_planner_config_set_screening");
        return *this;
    }
    const drystack_planner_config* get() const noexcept { return h_.get(); }

   private:
    detail::Handle<drystack_planner_config, drystack_planner_config_free> h_;
};

// A rock: generated, from the standard set, or the environment's next one.
class Rock {
   public:
    static Rock generate(double irregularity, uint32_t subdivisions = 3, double radius = 0.0625,
                         uint64_t seed = 1) {
        drystack_rock* r = nullptr;
        check(drystack_rock_generate(irregularity, subdivisions, radius, seed, &r), "drystack_rock_generate");
        return Rock(r);
    }
    static Rock standard(size_t index) {
        drystack_rock* r = nullptr;
        check(drystack_rock_standard(index, &r), "drystack_rock_standard");
        return Rock(r);
    }
    // A caller's closed mesh (vertices in m, triangles counter-clockwise from
    // outside) at a uniform density (kg/m³); see drystack_rock_from_mesh.
    static Rock from_mesh(const Mesh& m, double density, double friction = 0.6) {
        drystack_rock* r = nullptr;
        check(drystack_rock_from_mesh(m.vertices.data(), m.vertices.size() / 3, m.triangles.data(),
                                      m.triangles.size() / 3, density, friction, &r),
              "drystack_rock_from_mesh");
        return Rock(r);
    }
    // A scan file (PLY, OBJ or STL) in "m", "mm" or "auto" units; see
    // drystack_rock_from_file.
    static Rock from_file(const std::string& path, const std::string& units = "auto",
                          double density = 2700.0, double friction = 0.6) {
        drystack_rock* r = nullptr;
        check(drystack_rock_from_file(path.c_str(), units.c_str(), density, friction, &r),
              "drystack_rock_from_file");
        return Rock(r);
    }
    explicit Rock(drystack_rock* owned) : h_(owned) {}
    // Mass (kg), centre of mass (m, rock frame) and inertia about it (kg·m², row-major).
    struct MassProperties {
        double mass;
        std::array<double, 3> com;
        std::array<double, 9> inertia;
    };
    MassProperties mass_properties() const {
        MassProperties p{};
        check(drystack_rock_mass_properties(h_.get(), &p.mass, p.com.data(), p.inertia.data()),
              "drystack_rock_mass_properties");
        return p;
    }
    // The rock frame's origin in the scan's frame, m (zero unless read from a file).
    std::array<double, 3> source_offset() const {
        std::array<double, 3> o{};
        check(drystack_rock_source_offset(h_.get(), o.data()), "drystack_rock_source_offset");
        return o;
    }
    // The probabilities of its stable resting poses, most probable first.
    std::vector<double> stable_poses() const {
        size_t n = 0;
        check(drystack_rock_stable_poses(h_.get(), nullptr, 0, &n), "drystack_rock_stable_poses");
        std::vector<double> p(n);
        check(drystack_rock_stable_poses(h_.get(), p.data(), p.size(), &n), "drystack_rock_stable_poses");
        return p;
    }
    // A copy turned onto its stable pose k (0: the most probable).
    Rock resting(size_t k) const {
        drystack_rock* r = nullptr;
        check(drystack_rock_resting(h_.get(), k, &r), "drystack_rock_resting");
        return Rock(r);
    }
    // The pose of the rock's scan when its centre of mass rests at `com_pose`.
    drystack_pose source_pose(const drystack_pose& com_pose) const {
        drystack_pose p{};
        check(drystack_rock_source_pose(h_.get(), &com_pose, &p), "drystack_rock_source_pose");
        return p;
    }
    // Convex pieces the physics simulates it as: 1 for its hull, more when concave.
    size_t convex_pieces() const {
        size_t n = 0;
        check(drystack_rock_convex_pieces(h_.get(), &n), "drystack_rock_convex_pieces");
        return n;
    }
    void write_obj(const std::string& path) const {
        check(drystack_rock_write_obj(h_.get(), path.c_str()), "drystack_rock_write_obj");
    }
    void write_urdf(const std::string& path, const std::string& mesh_filename) const {
        check(drystack_rock_write_urdf(h_.get(), path.c_str(), mesh_filename.c_str()),
              "drystack_rock_write_urdf");
    }
    Mesh mesh() const {
        size_t nv = 0, nt = 0;
        check(drystack_rock_counts(h_.get(), &nv, &nt), "drystack_rock_counts");
        Mesh m{std::vector<double>(3 * nv), std::vector<uint32_t>(3 * nt)};
        check(drystack_rock_mesh(h_.get(), m.vertices.data(), m.vertices.size(), m.triangles.data(),
                                 m.triangles.size()),
              "drystack_rock_mesh");
        return m;
    }
    const drystack_rock* get() const noexcept { return h_.get(); }
    // Dropped on empty ground at (x, y) m, touching it (see drystack_drop);
    // a blow-up or time limit is a result with truncated = 1, not an exception.
    drystack_drop_result drop(double x, double y, const EnvConfig* config = nullptr) const {
        drystack_drop_result r{};
        check(drystack_drop(h_.get(), config ? config->get() : nullptr, x, y, nullptr, &r), "drystack_drop");
        return r;
    }

   private:
    detail::Handle<drystack_rock, drystack_rock_free> h_;
};

// The object map of a mesh turned by `yaw` (rad): side² floats (see drystack_object_map).
inline std::vector<float> object_map(const Mesh& m, double yaw = 0.0, double pixel = kPixel,
                                     size_t side = kObjectSide) {
    std::vector<float> out(side * side);
    check(drystack_object_map(m.vertices.data(), m.vertices.size() / 3, m.triangles.data(),
                              m.triangles.size() / 3, yaw, pixel, side, out.data(), out.size()),
          "drystack_object_map");
    return out;
}

// The elevation map of a point cloud (x y z per point, m; see drystack_elevation_map).
inline std::vector<float> elevation_map(const std::vector<double>& points, double origin_x, double origin_y,
                                        double pixel = kPixel, size_t rows = kSide, size_t cols = kSide,
                                        drystack_empty_cells empty = DRYSTACK_EMPTY_GROUND) {
    std::vector<float> out(rows * cols);
    check(drystack_elevation_map(points.data(), points.size() / 3, origin_x, origin_y, pixel, rows, cols,
                                 empty, out.data(), out.size()),
          "drystack_elevation_map");
    return out;
}

// The three maps an environment observes.
struct Maps {
    std::vector<float> overhead, goal, object;
};

// The thesis's stacking environment.
class Env {
   public:
    Env() : Env(static_cast<const drystack_env_config*>(nullptr)) {}
    explicit Env(const EnvConfig& config) : Env(config.get()) {}
    // Over a folder of the caller's OBJ + URDF rocks.
    static Env from_dir(const std::string& dir, const EnvConfig* config = nullptr) {
        drystack_env* e = nullptr;
        check(drystack_env_new_from_dir(config ? config->get() : nullptr, dir.c_str(), &e),
              "drystack_env_new_from_dir");
        return Env(e);
    }
    // Over the caller's rocks (copied).
    static Env from_rocks(const std::vector<const Rock*>& rocks, const EnvConfig* config = nullptr) {
        std::vector<const drystack_rock*> handles;
        for (const Rock* r : rocks) handles.push_back(r ? r->get() : nullptr);
        drystack_env* e = nullptr;
        check(drystack_env_new_from_rocks(config ? config->get() : nullptr, handles.data(), handles.size(), &e),
              "drystack_env_new_from_rocks");
        return Env(e);
    }
    // Steps each of `envs` (distinct) with its action, in parallel; all or none move.
    static std::vector<drystack_step_result> step_many(const std::vector<Env*>& envs,
                                                       const std::vector<uint32_t>& actions) {
        if (envs.size() != actions.size())
            throw std::invalid_argument("drystack::Env::step_many: one action per environment");
        std::vector<drystack_env*> handles;
        for (Env* e : envs) handles.push_back(e ? e->h_.get() : nullptr);
        std::vector<drystack_step_result> out(envs.size());
        check(drystack_env_step_many(handles.data(), handles.size(), actions.data(), out.data()),
              "drystack_env_step_many");
        return out;
    }
    // The placement error the last step was executed with (exact = 1: none).
    drystack_placement_error last_placement_error() {
        drystack_placement_error e{};
        check(drystack_env_last_placement_error(h_.get(), &e), "drystack_env_last_placement_error");
        return e;
    }
    // Map sides (overhead, object) and the number of actions.
    struct Dims {
        size_t overhead_side, object_side, n_actions;
    };
    Dims dims() const {
        Dims d{};
        check(drystack_env_dims(h_.get(), &d.overhead_side, &d.object_side, &d.n_actions), "drystack_env_dims");
        return d;
    }
    Site site() const {
        Site s;
        check(drystack_env_site(h_.get(), &s.pixel, &s.rows, &s.cols, &s.object_pixels, &s.max_z),
              "drystack_env_site");
        return s;
    }
    void reset(uint64_t seed) { check(drystack_env_reset(h_.get(), seed), "drystack_env_reset"); }
    drystack_step_result step(uint32_t action) {
        drystack_step_result r;
        check(drystack_env_step(h_.get(), action, &r), "drystack_env_step");
        return r;
    }
    // step() with the rock turned by `yaw` (rad, counter-clockwise seen from above).
    drystack_step_result step_yaw(uint32_t action, double yaw) {
        drystack_step_result r;
        check(drystack_env_step_yaw(h_.get(), action, yaw, &r), "drystack_env_step_yaw");
        return r;
    }
    Maps maps() const {
        const Site s = site();
        Maps m{std::vector<float>(s.rows * s.cols), std::vector<float>(s.rows * s.cols),
               std::vector<float>(s.object_pixels * s.object_pixels)};
        check(drystack_env_maps(h_.get(), m.overhead.data(), m.overhead.size(), m.goal.data(), m.goal.size(),
                                m.object.data(), m.object.size()),
              "drystack_env_maps");
        return m;
    }
    Rock next_rock() {
        drystack_rock* r = nullptr;
        check(drystack_env_next_rock(h_.get(), &r), "drystack_env_next_rock");
        return Rock(r);
    }

   private:
    explicit Env(const drystack_env_config* config) {
        drystack_env* e = nullptr;
        check(drystack_env_new(config, &e), "drystack_env_new");
        h_.reset(e);
    }
    explicit Env(drystack_env* owned) : h_(owned) {}
    detail::Handle<drystack_env, drystack_env_free> h_;
};

// A placement decision: the action (i·97 + j) and the rock's placing pose.
struct Plan {
    uint32_t action;
    drystack_pose pose;
    // The yaw to place at (rad, for Env::step_yaw): the pose's turn about
    // the vertical (0 for the policies of the unrotated action space).
    double yaw() const { return 2.0 * std::atan2(pose.orientation_xyzw[2], pose.orientation_xyzw[3]); }
};

// A policy's decision: the action (i·97 + j) and the yaw to place at (rad,
// for Env::step_yaw; 0 for the policies of the unrotated action space).
struct Decision {
    uint32_t action;
    double yaw;
};

// A policy: "learned", a baseline by name, or a network checkpoint file.
class Policy {
   public:
    explicit Policy(const std::string& name, uint64_t seed = 0) {
        drystack_policy* p = nullptr;
        check(drystack_policy_new(name.c_str(), seed, &p), "drystack_policy_new");
        h_.reset(p);
    }
    static Policy load(const std::string& path) {
        drystack_policy* p = nullptr;
        check(drystack_policy_load(path.c_str(), &p), "drystack_policy_load");
        return Policy(p);
    }
    // The action (i·97 + j) of the unrotated action space, and the value map
    // (97·97, higher preferred) where the policy has one (else empty).
    std::pair<uint32_t, std::vector<float>> act_values(const std::vector<float>& overhead,
                                                       const std::vector<float>& goal,
                                                       const std::vector<float>& object) {
        uint32_t action = 0;
        std::vector<float> values(97 * 97);
        int32_t has = 0;
        check(drystack_policy_act(h_.get(), overhead.data(), kSide, kSide, goal.data(), object.data(), kObjectSide,
                                  &action, values.data(), values.size(), &has),
              "drystack_policy_act");
        if (!has) values.clear();
        return {action, values};
    }
    // The unrotated proposal (identity orientation), without simulation.
    Plan propose_unrotated(const std::vector<float>& overhead, const std::vector<float>& goal,
                           const std::vector<float>& object, double pixel = kPixel) {
        Plan out{};
        check(drystack_policy_propose(h_.get(), overhead.data(), kSide, kSide, goal.data(), object.data(),
                                      kObjectSide, pixel, &out.pose, &out.action),
              "drystack_policy_propose");
        return out;
    }
    // The decision for maps of kSide² (overhead, goal) and kObjectSide² (object).
    Decision act(const std::vector<float>& overhead, const std::vector<float>& goal,
                 const std::vector<float>& object) {
        Decision out{};
        check(drystack_policy_act_with_yaw(h_.get(), overhead.data(), kSide, kSide, goal.data(), object.data(),
                                           kObjectSide, &out.action, &out.yaw),
              "drystack_policy_act_with_yaw");
        return out;
    }
    // The proposed placement, without simulation, for maps of kSide²
    // (overhead, goal) and kObjectSide² (object) at `pixel` m.
    Plan propose(const std::vector<float>& overhead, const std::vector<float>& goal,
                 const std::vector<float>& object, double pixel = kPixel) {
        Plan out{};
        check(drystack_policy_propose_yaw(h_.get(), overhead.data(), kSide, kSide, goal.data(), object.data(),
                                          kObjectSide, pixel, &out.pose, &out.action),
              "drystack_policy_propose_yaw");
        return out;
    }

   private:
    explicit Policy(drystack_policy* owned) : h_(owned) {}
    detail::Handle<drystack_policy, drystack_policy_free> h_;
};

// A controller's own structure for physics-checked planning: the rocks it
// has built at their resting poses, and its goal (see drystack_scene_plan).
class Scene {
   public:
    Scene() : Scene(static_cast<const drystack_env_config*>(nullptr)) {}
    explicit Scene(const EnvConfig& config) : Scene(config.get()) {}
    // The goal rectangle on the ground, m (filled up to 0.25 m).
    void set_goal(double x_min, double y_min, double x_max, double y_max) {
        check(drystack_scene_set_goal(h_.get(), x_min, y_min, x_max, y_max), "drystack_scene_set_goal");
    }
    // A rock of the structure, its centre of mass resting at `pose`.
    void add_rock(const Rock& rock, const drystack_pose& pose) {
        check(drystack_scene_add_rock(h_.get(), rock.get(), &pose), "drystack_scene_add_rock");
    }
    uint32_t rock_count() const {
        uint32_t n = 0;
        check(drystack_scene_rock_count(h_.get(), &n), "drystack_scene_rock_count");
        return n;
    }
    // The resting pose of rock `index`, as added.
    drystack_pose rock_pose(uint32_t index) const {
        drystack_pose p{};
        check(drystack_scene_rock_pose(h_.get(), index, &p), "drystack_scene_rock_pose");
        return p;
    }
    // Adds a rock by simulation from its release pose; returns where it rests.
    drystack_pose settle_rock(const Rock& rock, const drystack_pose& release) {
        drystack_pose rest{};
        check(drystack_scene_settle_rock(h_.get(), rock.get(), &release, &rest), "drystack_scene_settle_rock");
        return rest;
    }
    // Corrects rock `index`'s resting pose to the one the controller measured.
    void set_rock_pose(uint32_t index, const drystack_pose& pose) {
        check(drystack_scene_set_rock_pose(h_.get(), index, &pose), "drystack_scene_set_rock_pose");
    }
    // The last plan's sampled outcomes (samples 0: it planned exactly).
    drystack_spread last_spread() const {
        drystack_spread s{};
        check(drystack_scene_last_spread(h_.get(), &s), "drystack_scene_last_spread");
        return s;
    }
    // How far a rock may reach below the ground, off the map or into another, m.
    void set_tolerance(double metres) {
        check(drystack_scene_set_tolerance(h_.get(), metres), "drystack_scene_set_tolerance");
    }
    // Where to place rocks[0] (rocks[1..]: the next ones, if known).
    drystack_placement plan(const std::vector<const Rock*>& rocks, const PlannerConfig& config = PlannerConfig()) {
        std::vector<const drystack_rock*> handles;
        for (const Rock* r : rocks) handles.push_back(r ? r->get() : nullptr);
        drystack_placement out{};
        check(drystack_scene_plan(h_.get(), handles.data(), handles.size(), config.get(), &out),
              "drystack_scene_plan");
        return out;
    }
    // plan_faces's answer: the placement, the stable pose chosen, the scan's 6-DoF pose.
    struct FacePlacement {
        drystack_placement placement;
        uint32_t face;
        drystack_pose source_pose;
    };
    // Where and on which of its `faces` most probable stable poses to place `rock`.
    FacePlacement plan_faces(const Rock& rock, uint32_t faces, const PlannerConfig& config = PlannerConfig()) {
        FacePlacement out{};
        check(drystack_scene_plan_faces(h_.get(), rock.get(), faces, config.get(), &out.placement, &out.face,
                                        &out.source_pose),
              "drystack_scene_plan_faces");
        return out;
    }
    // Which of `pile` goes next, on which of its `faces` most probable stable poses, and where
    // (placement.rock: its index in `pile`); `keep` forms are simulated (0: the default).
    FacePlacement plan_pile(const std::vector<const Rock*>& pile, uint32_t faces, uint32_t keep = 0,
                            const PlannerConfig& config = PlannerConfig()) {
        std::vector<const drystack_rock*> handles;
        for (const Rock* r : pile) handles.push_back(r ? r->get() : nullptr);
        FacePlacement out{};
        check(drystack_scene_plan_pile(h_.get(), handles.data(), handles.size(), faces, keep, config.get(),
                                       &out.placement, &out.face, &out.source_pose),
              "drystack_scene_plan_pile");
        return out;
    }
    Site site() const {
        Site s;
        check(drystack_scene_site(h_.get(), &s.pixel, &s.rows, &s.cols, &s.object_pixels, &s.max_z),
              "drystack_scene_site");
        return s;
    }
    // IoU of the scene's rocks with its goal.
    double iou() const {
        double v = 0.0;
        check(drystack_scene_iou(h_.get(), &v), "drystack_scene_iou");
        return v;
    }

   private:
    explicit Scene(const drystack_env_config* config) {
        drystack_scene* s = nullptr;
        check(drystack_scene_new(config, &s), "drystack_scene_new");
        h_.reset(s);
    }
    detail::Handle<drystack_scene, drystack_scene_free> h_;
};

}  // namespace drystack

#endif  // DRYSTACK_HPP
