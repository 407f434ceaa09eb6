// drystack's C layer over Bullet. It rebuilds, call for call, what PyBullet's
// physics server does for stackrl: the world in createEmptyDynamicsWorld, the
// ground of createCollisionShape + createMultiBody, the rocks of loadURDF, and
// the pose and velocity resets of processInitPoseCommand. Bit-for-bit parity
// with PyBullet depends on that order, so each block says which server code it
// mirrors.
//
// A second engine (settings.engine == DSB_ENGINE_RIGID) builds the same
// bodies as plain btRigidBody objects in a btDiscreteDynamicsWorld: not
// PyBullet, but the same masses, inertias and contact parameters, for
// drystack's fast mode. With settings.bare_shapes the collision shapes lose
// PyBullet's compound wrappers (the hull sits in the centre-of-mass frame).

#include "drystack_shim.h"

#include <btBulletDynamicsCommon.h>
#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftMultiBodyDynamicsWorld.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <new>
#include <type_traits>
#include <unordered_map>
#include <vector>

static_assert(std::is_same<btScalar, double>::value,
              "drystack needs Bullet in double precision (BT_USE_DOUBLE_PRECISION, pkg-config bullet-float64)");
static_assert(sizeof(dsb_pose) == 7 * sizeof(double), "dsb_pose layout");
static_assert(sizeof(dsb_state) == 13 * sizeof(double), "dsb_state layout");
static_assert(sizeof(dsb_settings) == 23 * sizeof(double) + 6 * sizeof(int32_t), "dsb_settings layout");
static_assert(sizeof(dsb_contact) == 2 * sizeof(int32_t) + 11 * sizeof(double), "dsb_contact layout");
static_assert(sizeof(dsb_hull_desc) == 2 * sizeof(void*) + 2 * sizeof(size_t) + 13 * sizeof(double),
              "dsb_hull_desc layout");

// A static triangle mesh's data and tree, immutable once built. Members are
// destroyed in reverse order: the shape that owns the tree goes before the
// array it reads, and the array before the vectors it points into.
struct MeshData {
    std::vector<double> vertices;
    std::vector<int> indices;
    std::unique_ptr<btTriangleIndexVertexArray> array;
    std::unique_ptr<btBvhTriangleMeshShape> tree_owner;
};

struct dsb_mesh {
    std::shared_ptr<const MeshData> data;
};

namespace {

bool finite3(const double* v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// One body of either engine: `mb` + `col` (multibody) or `rb` (rigid).
struct Body {
    btMultiBody* mb = nullptr;
    btMultiBodyLinkCollider* col = nullptr;
    btRigidBody* rb = nullptr;
    // Shapes owned by this body; the ground uses only `outer` and `box`.
    btCompoundShape* outer = nullptr;
    btCompoundShape* inner = nullptr;
    // One hull per convex piece; a convex rock has one.
    std::vector<btConvexHullShape*> hulls;
    btBoxShape* box = nullptr;
    // A static triangle mesh (a scanned ground): this world's shape over the
    // shared data and tree, which `mesh_data` keeps alive.
    btBvhTriangleMeshShape* mesh = nullptr;
    std::shared_ptr<const MeshData> mesh_data;
    bool dynamic = false;

    bool live() const { return mb || rb; }
    const btCollisionObject* object() const {
        return rb ? static_cast<const btCollisionObject*>(rb) : static_cast<const btCollisionObject*>(col);
    }
    // Centre-of-mass position, world-from-body rotation and velocities.
    btVector3 position() const { return rb ? rb->getCenterOfMassPosition() : mb->getBasePos(); }
    btQuaternion orientation() const {
        return rb ? rb->getCenterOfMassTransform().getRotation() : mb->getWorldToBaseRot().inverse();
    }
    btVector3 linear_velocity() const { return rb ? rb->getLinearVelocity() : mb->getBaseVel(); }
    // The stored rotation is finite (checked every step: no conversion to a quaternion).
    bool finite_rotation() const {
        if (rb) {
            const btMatrix3x3& m = rb->getCenterOfMassTransform().getBasis();
            for (int r = 0; r < 3; ++r)
                if (!finite3(&m[r][0])) return false;
            return true;
        }
        const btQuaternion& q = mb->getWorldToBaseRot();
        return std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]) && std::isfinite(q[3]);
    }
    btVector3 angular_velocity() const { return rb ? rb->getAngularVelocity() : mb->getBaseOmega(); }
};

std::once_flag g_dbvt_margin_once;

bool finite_pose(const dsb_pose& p) {
    return finite3(p.position) && std::isfinite(p.orientation[0]) && std::isfinite(p.orientation[1]) &&
           std::isfinite(p.orientation[2]) && std::isfinite(p.orientation[3]);
}

// The speed stackrl compares with its threshold: numpy's norm of the 3-vector.
double norm3(const btVector3& v) {
    return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// `mb_world` is null in a rigid-body world, which holds no multibodies.
void free_body(btDiscreteDynamicsWorld* world, btMultiBodyDynamicsWorld* mb_world, Body& b) {
    if (b.rb) {
        world->removeRigidBody(b.rb);
    }
    if (b.mb && mb_world) {
        mb_world->removeMultiBody(b.mb);
    }
    if (b.col) {
        world->removeCollisionObject(b.col);
    }
    delete b.rb;
    delete b.col;
    delete b.mb;
    delete b.outer;
    delete b.inner;
    for (btConvexHullShape* h : b.hulls) delete h;
    delete b.box;
    delete b.mesh;
    b = Body();
}

// The rigid engine's world: btDiscreteDynamicsWorld with its own growth of
// the broadphase boxes. Bullet grows every box by the process-wide
// gContactBreakingThreshold (0.02 m), which the multibody worlds of the exact
// mode must keep; here each world has its own value.
class PaddedWorld : public btDiscreteDynamicsWorld {
public:
    PaddedWorld(btDispatcher* d, btBroadphaseInterface* b, btConstraintSolver* s, btCollisionConfiguration* c,
                btScalar padding)
        : btDiscreteDynamicsWorld(d, b, s, c), m_padding(padding) {}

    // btCollisionWorld::updateSingleAabb with m_padding for the threshold.
    void update_padded_aabb(btCollisionObject* o) {
        btVector3 lo, hi;
        o->getCollisionShape()->getAabb(o->getWorldTransform(), lo, hi);
        btVector3 pad(m_padding, m_padding, m_padding);
        lo -= pad;
        hi += pad;
        if (getDispatchInfo().m_useContinuous && o->getInternalType() == btCollisionObject::CO_RIGID_BODY &&
            !o->isStaticOrKinematicObject()) {
            btVector3 lo2, hi2;
            o->getCollisionShape()->getAabb(o->getInterpolationWorldTransform(), lo2, hi2);
            lo.setMin(lo2 - pad);
            hi.setMax(hi2 + pad);
        }
        // As Bullet does: a body whose box is absurd (a blow-up, NaN) leaves
        // the simulation instead of reaching the broadphase.
        if (o->isStaticObject() || (hi - lo).length2() < btScalar(1e12))
            m_broadphasePairCache->setAabb(o->getBroadphaseHandle(), lo, hi, m_dispatcher1);
        else
            o->setActivationState(DISABLE_SIMULATION);
    }

    void updateAabbs() override {
        for (int i = 0; i < m_collisionObjects.size(); ++i) {
            btCollisionObject* o = m_collisionObjects[i];
            if (m_forceUpdateAllAabbs || o->isActive()) update_padded_aabb(o);
        }
    }

private:
    btScalar m_padding;
};

// The rigid engine's dispatcher: it skips the narrowphase query (GJK) of a
// pair whose relative pose has hardly changed since its last query, and only
// refreshes the pair's persistent contact points, as the query itself would
// have done. In a resting pile most pairs are such pairs.
class ReuseDispatcher : public btCollisionDispatcher {
public:
    ReuseDispatcher(btCollisionConfiguration* c, btScalar reuse) : btCollisionDispatcher(c), m_reuse(reuse) {
        if (reuse > 0) setNearCallback(&ReuseDispatcher::near_callback);
    }

    // Forgets every pair of `o` (a body about to be freed: its address may be reused).
    void forget(const btCollisionObject* o) {
        for (auto it = m_last.begin(); it != m_last.end();) {
            if (it->first.a == o || it->first.b == o)
                it = m_last.erase(it);
            else
                ++it;
        }
    }

private:
    struct Key {
        const btCollisionObject* a;
        const btCollisionObject* b;
        bool operator==(const Key& o) const { return a == o.a && b == o.b; }
    };
    struct KeyHash {
        size_t operator()(const Key& k) const {
            size_t h = std::hash<const void*>()(k.a);
            return h ^ (std::hash<const void*>()(k.b) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2));
        }
    };

    // A pair's relative pose at its last query, its rotation converted once.
    struct RelPose {
        btVector3 origin;
        btQuaternion rotation;
    };

    // How far a point 0.1 m from the origin moves between two relative poses, about.
    static btScalar motion(const RelPose& x, const RelPose& y) {
        btScalar dq = btFabs(x.rotation.dot(y.rotation));
        btScalar angle = dq >= 1 ? 0 : 2 * btAcos(dq);
        return (x.origin - y.origin).length() + btScalar(0.1) * angle;
    }

    static void near_callback(btBroadphasePair& pair, btCollisionDispatcher& d, const btDispatcherInfo& info) {
        ReuseDispatcher& self = static_cast<ReuseDispatcher&>(d);
        const btCollisionObject* a = static_cast<const btCollisionObject*>(pair.m_pProxy0->m_clientObject);
        const btCollisionObject* b = static_cast<const btCollisionObject*>(pair.m_pProxy1->m_clientObject);
        btTransform t = a->getWorldTransform().inverseTimes(b->getWorldTransform());
        RelPose rel{t.getOrigin(), t.getRotation()};
        auto it = self.m_last.find(Key{a, b});
        if (pair.m_algorithm && it != self.m_last.end() && motion(it->second, rel) < self.m_reuse) {
            btManifoldArray manifolds;
            pair.m_algorithm->getAllContactManifolds(manifolds);
            for (int i = 0; i < manifolds.size(); ++i) {
                btPersistentManifold* m = manifolds[i];
                m->refreshContactPoints(m->getBody0()->getWorldTransform(), m->getBody1()->getWorldTransform());
            }
            return;
        }
        btCollisionDispatcher::defaultNearCallback(pair, d, info);
        if (!pair.m_algorithm) return;
        if (it != self.m_last.end())
            it->second = rel;
        else
            self.m_last.emplace(Key{a, b}, rel);
    }

    btScalar m_reuse;
    std::unordered_map<Key, RelPose, KeyHash> m_last;
};

}  // namespace

struct dsb_world {
    dsb_settings settings{};
    btSoftBodyRigidBodyCollisionConfiguration* config = nullptr;
    btCollisionDispatcher* dispatcher = nullptr;
    btHashedOverlappingPairCache* pair_cache = nullptr;
    btDbvtBroadphase* broadphase = nullptr;
    btConstraintSolver* solver = nullptr;
    // The world of either engine; `mb_world` is the same object in the
    // multibody engine and null in the rigid one.
    btDiscreteDynamicsWorld* world = nullptr;
    btSoftMultiBodyDynamicsWorld* mb_world = nullptr;
    std::vector<Body> bodies;

    bool rigid() const { return settings.engine == DSB_ENGINE_RIGID; }

    ~dsb_world() {
        if (world) {
            for (size_t i = bodies.size(); i-- > 0;) {
                free_body(world, mb_world, bodies[i]);
            }
        }
        delete world;
        delete solver;
        delete broadphase;
        delete pair_cache;
        delete dispatcher;
        delete config;
    }

    Body* body(int32_t id) {
        if (id < 0 || static_cast<size_t>(id) >= bodies.size()) return nullptr;
        Body* b = &bodies[static_cast<size_t>(id)];
        return b->live() ? b : nullptr;
    }
    const Body* body(int32_t id) const { return const_cast<dsb_world*>(this)->body(id); }
};

namespace {

// Mirrors PhysicsServerCommandProcessor::processInitPoseCommand after the
// flags are applied: forward kinematics, collider transforms, broadphase AABB.
void sync_after_reset(dsb_world* w, btMultiBody* mb) {
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    mb->forwardKinematics(scratch_q, scratch_m);
    int n_links = mb->getNumLinks();
    scratch_q.resize(n_links + 1);
    scratch_m.resize(n_links + 1);
    mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
    w->world->updateSingleAabb(mb->getBaseCollider());
}

// Mirrors the tail of ConvertURDF2Bullet: finalise, set the base frame, sync
// the collider and add the multibody to the world.
void finish_multibody(dsb_world* w, btMultiBody* mb, const btTransform& base) {
    mb->setHasSelfCollision(false);
    mb->finalizeMultiDof();
    mb->setBaseWorldTransform(base);
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    mb->forwardKinematics(scratch_q, scratch_m);
    mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
    w->mb_world->addMultiBody(mb);
}

// A rigid body whose frame is the centre-of-mass frame `com_frame`.
btRigidBody* new_rigid_body(dsb_world* w, double mass, btCollisionShape* shape, const btVector3& inertia,
                            const btTransform& com_frame, double friction) {
    btRigidBody::btRigidBodyConstructionInfo ci(mass, nullptr, shape, inertia);
    ci.m_startWorldTransform = com_frame;
    // A contact's coefficient is the product of its two bodies': scaling
    // each by the square root scales every contact by friction_scale.
    ci.m_friction = friction * std::sqrt(w->settings.friction_scale);
    ci.m_restitution = 0;
    if (mass > 0) {
        ci.m_linearDamping = w->settings.linear_damping;
        ci.m_angularDamping = w->settings.angular_damping;
    }
    btRigidBody* rb = new btRigidBody(ci);
    // The placing procedure zeroes the new rock's velocity for many steps;
    // a sleeping island would freeze it in mid-air.
    rb->setActivationState(DISABLE_DEACTIVATION);
    return rb;
}

void configure(dsb_world* w) {
    const dsb_settings& s = w->settings;
    btContactSolverInfo& info = w->world->getSolverInfo();
    info.m_numIterations = s.num_solver_iterations;
    info.m_solverMode = s.solver_mode;
    info.m_erp = s.erp;
    info.m_erp2 = s.erp2;
    info.m_frictionERP = s.friction_erp;
    info.m_globalCfm = s.global_cfm;
    info.m_linearSlop = s.linear_slop;
    info.m_warmstartingFactor = s.warmstarting_factor;
    info.m_articulatedWarmstartingFactor = s.articulated_warmstarting_factor;
    info.m_leastSquaresResidualThreshold = s.least_squares_residual_threshold;
    info.m_restitutionVelocityThreshold = s.restitution_velocity_threshold;
    info.m_splitImpulse = s.split_impulse;
    info.m_splitImpulsePenetrationThreshold = s.split_impulse_penetration_threshold;
    info.m_splitImpulseTurnErp = s.split_impulse_turn_erp;
    info.m_maxGyroscopicForce = s.max_gyroscopic_force;
    info.m_minimumSolverBatchSize = 0;
}

// The ground of stackrl's Simulator.reset: createCollisionShape(GEOM_BOX,
// halfExtents=[10,10,1], collisionFramePosition=[0,0,-1]) then
// createMultiBody(baseMass=0, ...). One compound (margin 0) holds the box.
void add_ground(dsb_world* w) {
    Body b;
    b.box = new btBoxShape(btVector3(10, 10, 1));
    b.box->setMargin(w->settings.ground_margin);
    b.outer = new btCompoundShape();
    btTransform child;
    child.setIdentity();
    child.setOrigin(btVector3(0, 0, -1));
    child.setRotation(btQuaternion(0, 0, 0, 1));
    btTransform inertial;
    inertial.setIdentity();
    b.outer->addChildShape(inertial.inverse() * child, b.box);

    int group = int(btBroadphaseProxy::StaticFilter);
    int mask = int(btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
    if (w->rigid()) {
        btTransform frame;
        frame.setIdentity();
        btCollisionShape* shape = b.outer;
        if (w->settings.bare_shapes) {
            frame.setOrigin(btVector3(0, 0, -1));
            delete b.outer;
            b.outer = nullptr;
            shape = b.box;
        }
        b.rb = new_rigid_body(w, 0, shape, btVector3(0, 0, 0), frame, w->settings.ground_friction);
        w->world->addRigidBody(b.rb, group, mask);
        b.dynamic = false;
        w->bodies.push_back(b);
        return;
    }

    b.mb = new btMultiBody(0, 0, btVector3(0, 0, 0), true, false);
    b.col = new btMultiBodyLinkCollider(b.mb, -1);
    b.col->setCollisionShape(b.outer);
    btTransform root;
    root.setIdentity();
    root.setOrigin(btVector3(0, 0, 0));
    root.setRotation(btQuaternion(0, 0, 0, 1));
    b.col->setWorldTransform(root);
    w->world->addCollisionObject(b.col, group, mask);
    b.col->setFriction(w->settings.ground_friction);
    b.col->setCollisionFlags(b.col->getCollisionFlags() | btCollisionObject::CF_STATIC_OBJECT);
    b.mb->setBaseCollider(b.col);
    finish_multibody(w, b.mb, root * inertial);
    b.dynamic = false;
    w->bodies.push_back(b);
}

}  // namespace

#define DSB_GUARD_BEGIN try {
#define DSB_GUARD_END                   \
    }                                   \
    catch (const std::bad_alloc&) {     \
        return DSB_ERR_EXCEPTION;       \
    }                                   \
    catch (...) {                       \
        return DSB_ERR_EXCEPTION;       \
    }

extern "C" {

size_t dsb_sizeof_settings(void) { return sizeof(dsb_settings); }
size_t dsb_sizeof_pose(void) { return sizeof(dsb_pose); }
size_t dsb_sizeof_state(void) { return sizeof(dsb_state); }
size_t dsb_sizeof_hull_desc(void) { return sizeof(dsb_hull_desc); }
size_t dsb_sizeof_contact(void) { return sizeof(dsb_contact); }
int32_t dsb_scalar_is_double(void) { return sizeof(btScalar) == sizeof(double) ? 1 : 0; }

dsb_status dsb_world_new(const dsb_settings* settings, dsb_world** out) {
    if (!settings || !out) return DSB_ERR_NULL;
    *out = nullptr;
    if ((settings->engine != DSB_ENGINE_MULTIBODY && settings->engine != DSB_ENGINE_RIGID) ||
        (settings->bare_shapes != 0 && settings->engine != DSB_ENGINE_RIGID) ||
        !(settings->aabb_padding >= 0) || !std::isfinite(settings->aabb_padding) ||
        !(settings->contact_reuse >= 0) || !std::isfinite(settings->contact_reuse) ||
        (settings->contact_reuse > 0 && settings->engine != DSB_ENGINE_RIGID) ||
        !(settings->friction_scale > 0) || !std::isfinite(settings->friction_scale) ||
        (settings->friction_scale != 1 && settings->engine != DSB_ENGINE_RIGID))
        return DSB_ERR_BAD_ARGUMENT;
    DSB_GUARD_BEGIN
    // PyBullet sets this global in createEmptyDynamicsWorld; it is the same
    // value for every world, so setting it once per process is enough.
    std::call_once(g_dbvt_margin_once, [] { gDbvtMargin = btScalar(0); });

    dsb_world* w = new dsb_world();
    w->settings = *settings;
    w->config = new btSoftBodyRigidBodyCollisionConfiguration();
    if (settings->engine == DSB_ENGINE_RIGID)
        w->dispatcher = new ReuseDispatcher(w->config, settings->contact_reuse);
    else
        w->dispatcher = new btCollisionDispatcher(w->config);
    w->pair_cache = new btHashedOverlappingPairCache();
    w->broadphase = new btDbvtBroadphase(w->pair_cache);
    w->broadphase->setVelocityPrediction(0);
    if (w->rigid()) {
        w->solver = new btSequentialImpulseConstraintSolver();
        w->world = new PaddedWorld(w->dispatcher, w->broadphase, w->solver, w->config, settings->aabb_padding);
    } else {
        auto* solver = new btMultiBodyConstraintSolver();
        w->solver = solver;
        w->mb_world = new btSoftMultiBodyDynamicsWorld(w->dispatcher, w->broadphase, solver, w->config);
        w->world = w->mb_world;
    }
    w->world->setForceUpdateAllAabbs(settings->force_update_all_aabbs != 0);
    w->world->setGravity(btVector3(0, 0, 0));
    configure(w);
    w->world->setGravity(btVector3(settings->gravity[0], settings->gravity[1], settings->gravity[2]));
    add_ground(w);
    *out = w;
    return DSB_OK;
    DSB_GUARD_END
}

void dsb_world_free(dsb_world* world) {
    try {
        delete world;
    } catch (...) {
        // Destructors of Bullet objects do not throw; nothing can be done here.
    }
}

// Mirrors loadURDF of a stackrl rock: link compound (margin) -> child at -com
// -> mesh compound (margin) -> btConvexHullShape of the face corners.
dsb_status dsb_world_add_hull(dsb_world* w, const dsb_hull_desc* d, int32_t* out_id) {
    if (!w || !d || !out_id || (!d->points && d->n_points > 0) || (!d->piece_ends && d->n_pieces > 0))
        return DSB_ERR_NULL;
    if (d->n_points < 4 || !(d->mass > 0) || !std::isfinite(d->mass) || !finite3(d->com) ||
        !std::isfinite(d->friction) || !std::isfinite(d->margin) || !finite_pose(d->spawn))
        return DSB_ERR_BAD_ARGUMENT;
    for (size_t i = 0; i < 3 * d->n_points; ++i)
        if (!std::isfinite(d->points[i])) return DSB_ERR_BAD_ARGUMENT;
    for (size_t k = 0; k < d->n_pieces; ++k) {
        size_t start = k == 0 ? 0 : d->piece_ends[k - 1];
        if (d->piece_ends[k] < start + 4) return DSB_ERR_BAD_ARGUMENT;
    }
    if (d->n_pieces > 0 && d->piece_ends[d->n_pieces - 1] != d->n_points) return DSB_ERR_BAD_ARGUMENT;
    DSB_GUARD_BEGIN
    Body b;
    b.dynamic = true;
    // A convex rock is one piece of all the points.
    const size_t n_pieces = d->n_pieces > 0 ? d->n_pieces : 1;
    for (size_t k = 0; k < n_pieces; ++k) {
        size_t start = k == 0 ? 0 : d->piece_ends[k - 1];
        size_t end = d->n_pieces > 0 ? d->piece_ends[k] : d->n_points;
        btConvexHullShape* hull = new btConvexHullShape();
        b.hulls.push_back(hull);
        hull->setMargin(d->margin);
        for (size_t i = start; i < end; ++i) {
            btVector3 pt(d->points[3 * i], d->points[3 * i + 1], d->points[3 * i + 2]);
            hull->addPoint(pt * btVector3(1, 1, 1), false);
        }
        hull->recalcLocalAabb();
        hull->optimizeConvexHull();
    }

    // As PyBullet builds a mesh of several shapes: every hull a child of one
    // compound at the mesh frame's identity.
    btTransform identity;
    identity.setIdentity();
    b.inner = new btCompoundShape();
    b.inner->setMargin(d->margin);
    for (btConvexHullShape* hull : b.hulls) b.inner->addChildShape(identity, hull);

    btTransform inertial;
    inertial.setIdentity();
    inertial.setOrigin(btVector3(d->com[0], d->com[1], d->com[2]));
    b.outer = new btCompoundShape();
    b.outer->setMargin(d->margin);
    b.outer->addChildShape(inertial.inverse() * identity, b.inner);

    btVector3 inertia(0, 0, 0);
    b.outer->calculateLocalInertia(d->mass, inertia);

    if (w->rigid()) {
        btCollisionShape* shape = b.outer;
        if (w->settings.bare_shapes) {
            // The same hulls with their points in the centre-of-mass frame; the
            // inertia above stays PyBullet's (the compound's AABB-box rule). A
            // convex rock is its hull alone; pieces share one plain compound.
            btVector3 com(d->com[0], d->com[1], d->com[2]);
            std::vector<btConvexHullShape*> bare;
            for (btConvexHullShape* hull : b.hulls) {
                btConvexHullShape* h = new btConvexHullShape();
                bare.push_back(h);
                h->setMargin(d->margin);
                for (int i = 0; i < hull->getNumPoints(); ++i) h->addPoint(hull->getUnscaledPoints()[i] - com, false);
                h->recalcLocalAabb();
            }
            delete b.outer;
            delete b.inner;
            for (btConvexHullShape* h : b.hulls) delete h;
            b.outer = nullptr;
            b.inner = nullptr;
            b.hulls = bare;
            if (bare.size() == 1) {
                shape = bare[0];
            } else {
                b.inner = new btCompoundShape();
                b.inner->setMargin(d->margin);
                for (btConvexHullShape* h : bare) b.inner->addChildShape(identity, h);
                shape = b.inner;
            }
        }
        btTransform root;
        root.setIdentity();
        root.setOrigin(btVector3(d->spawn.position[0], d->spawn.position[1], d->spawn.position[2]));
        root.setRotation(btQuaternion(d->spawn.orientation[0], d->spawn.orientation[1], d->spawn.orientation[2],
                                      d->spawn.orientation[3]));
        b.rb = new_rigid_body(w, d->mass, shape, inertia, root * inertial, d->friction);
        w->world->addRigidBody(b.rb, int(btBroadphaseProxy::DefaultFilter), int(btBroadphaseProxy::AllFilter));
        w->bodies.push_back(b);
        *out_id = static_cast<int32_t>(w->bodies.size() - 1);
        return DSB_OK;
    }

    btTransform root;
    root.setIdentity();
    root.setOrigin(btVector3(d->spawn.position[0], d->spawn.position[1], d->spawn.position[2]));
    root.setRotation(btQuaternion(d->spawn.orientation[0], d->spawn.orientation[1], d->spawn.orientation[2],
                                  d->spawn.orientation[3]));

    b.mb = new btMultiBody(0, d->mass, inertia, false, false);
    b.mb->setLinearDamping(w->settings.linear_damping);
    b.mb->setAngularDamping(w->settings.angular_damping);
    b.col = new btMultiBodyLinkCollider(b.mb, -1);
    b.col->setCollisionShape(b.outer);
    b.col->setWorldTransform(root);
    w->world->addCollisionObject(b.col, int(btBroadphaseProxy::DefaultFilter), int(btBroadphaseProxy::AllFilter));
    b.col->setFriction(d->friction);
    b.mb->setBaseCollider(b.col);
    finish_multibody(w, b.mb, root * inertial);

    // Reuse a freed slot only at the end, so ids stay stable and creation order
    // (which decides Bullet's internal ordering) is what the caller did.
    w->bodies.push_back(b);
    *out_id = static_cast<int32_t>(w->bodies.size() - 1);
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_mesh_new(const double* vertices, size_t n_vertices, const uint32_t* triangles, size_t n_triangles,
                        dsb_mesh** out) {
    if (!vertices || !triangles || !out) return DSB_ERR_NULL;
    *out = nullptr;
    if (n_vertices < 3 || n_triangles < 1 || n_vertices > size_t(INT32_MAX) || n_triangles > size_t(INT32_MAX) / 3)
        return DSB_ERR_BAD_ARGUMENT;
    for (size_t k = 0; k < 3 * n_vertices; ++k)
        if (!std::isfinite(vertices[k])) return DSB_ERR_BAD_ARGUMENT;
    for (size_t k = 0; k < 3 * n_triangles; ++k)
        if (triangles[k] >= n_vertices) return DSB_ERR_BAD_ARGUMENT;
    DSB_GUARD_BEGIN
    auto data = std::make_shared<MeshData>();
    data->vertices.assign(vertices, vertices + 3 * n_vertices);
    data->indices.assign(triangles, triangles + 3 * n_triangles);
    btIndexedMesh part;
    part.m_numTriangles = int(n_triangles);
    part.m_triangleIndexBase = reinterpret_cast<const unsigned char*>(data->indices.data());
    part.m_triangleIndexStride = 3 * sizeof(int);
    part.m_numVertices = int(n_vertices);
    part.m_vertexBase = reinterpret_cast<const unsigned char*>(data->vertices.data());
    part.m_vertexStride = 3 * sizeof(double);
    part.m_indexType = PHY_INTEGER;
    part.m_vertexType = PHY_DOUBLE;
    data->array.reset(new btTriangleIndexVertexArray());
    data->array->addIndexedMesh(part, PHY_INTEGER);
    // The shape built as one world alone would build it; worlds borrow its
    // tree, so theirs are the same bit for bit.
    data->tree_owner.reset(new btBvhTriangleMeshShape(data->array.get(), true, true));
    *out = new dsb_mesh{std::move(data)};
    return DSB_OK;
    DSB_GUARD_END
}

void dsb_mesh_free(dsb_mesh* mesh) { delete mesh; }

dsb_status dsb_world_add_mesh(dsb_world* w, const dsb_mesh* m, int32_t* out_id) {
    if (!w || !m || !out_id) return DSB_ERR_NULL;
    DSB_GUARD_BEGIN
    Body b;
    b.mesh_data = m->data;
    // No tree of its own (the last argument): the shared one is set below.
    b.mesh = new btBvhTriangleMeshShape(m->data->array.get(), true, false);
    b.mesh->setOptimizedBvh(m->data->tree_owner->getOptimizedBvh());
    b.mesh->setMargin(w->settings.ground_margin);
    btTransform frame;
    frame.setIdentity();
    b.rb = new_rigid_body(w, 0, b.mesh, btVector3(0, 0, 0), frame, w->settings.ground_friction);
    b.rb->setCollisionFlags(b.rb->getCollisionFlags() | btCollisionObject::CF_STATIC_OBJECT);
    int group = int(btBroadphaseProxy::StaticFilter);
    int mask = int(btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
    w->world->addRigidBody(b.rb, group, mask);
    b.dynamic = false;
    w->bodies.push_back(std::move(b));
    *out_id = int32_t(w->bodies.size() - 1);
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_remove_body(dsb_world* w, int32_t id) {
    if (!w) return DSB_ERR_NULL;
    Body* b = w->body(id);
    if (!b || !b->dynamic) return DSB_ERR_BAD_BODY;
    DSB_GUARD_BEGIN
    if (b->rb) static_cast<ReuseDispatcher*>(w->dispatcher)->forget(b->rb);
    free_body(w->world, w->mb_world, *b);
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_step(dsb_world* w, double max_linear_speed, double max_angular_speed, int32_t* bad_body) {
    if (!w) return DSB_ERR_NULL;
    if (bad_body) *bad_body = -1;
    DSB_GUARD_BEGIN
    // PyBullet's processForwardDynamicsCommand: stepSimulation(dt, 0), one
    // internal step of exactly dt.
    w->world->stepSimulation(w->settings.time_step, 0);
    for (size_t i = 0; i < w->bodies.size(); ++i) {
        const Body& b = w->bodies[i];
        if (!b.live() || !b.dynamic) continue;
        btVector3 p = b.position();
        btVector3 v = b.linear_velocity();
        btVector3 om = b.angular_velocity();
        bool ok = finite3(&p[0]) && b.finite_rotation() && finite3(&v[0]) && finite3(&om[0]) &&
                  norm3(v) <= max_linear_speed && norm3(om) <= max_angular_speed;
        if (!ok) {
            if (bad_body) *bad_body = static_cast<int32_t>(i);
            return DSB_ERR_BLOW_UP;
        }
    }
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_reset_pose(dsb_world* w, int32_t id, const dsb_pose* pose) {
    if (!w || !pose) return DSB_ERR_NULL;
    Body* b = w->body(id);
    if (!b || !b->dynamic) return DSB_ERR_BAD_BODY;
    if (!finite_pose(*pose)) return DSB_ERR_BAD_ARGUMENT;
    DSB_GUARD_BEGIN
    btVector3 zero(0, 0, 0);
    btQuaternion orn(0, 0, 0, 1);
    orn.setValue(pose->orientation[0], pose->orientation[1], pose->orientation[2], pose->orientation[3]);
    if (b->rb) {
        btTransform t(orn, btVector3(pose->position[0], pose->position[1], pose->position[2]));
        b->rb->setCenterOfMassTransform(t);
        b->rb->setLinearVelocity(zero);
        b->rb->setAngularVelocity(zero);
        b->rb->setInterpolationLinearVelocity(zero);
        b->rb->setInterpolationAngularVelocity(zero);
        static_cast<PaddedWorld*>(w->world)->update_padded_aabb(b->rb);
        return DSB_OK;
    }
    btMultiBody* mb = b->mb;
    mb->setBaseVel(zero);
    mb->setBasePos(btVector3(pose->position[0], pose->position[1], pose->position[2]));
    mb->setBaseOmega(zero);
    btQuaternion inv(orn);
    mb->setWorldToBaseRot(inv.inverse());
    sync_after_reset(w, mb);
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_set_velocity(dsb_world* w, int32_t id, const double linear[3], const double angular[3]) {
    if (!w || !linear || !angular) return DSB_ERR_NULL;
    Body* b = w->body(id);
    if (!b || !b->dynamic) return DSB_ERR_BAD_BODY;
    if (!finite3(linear) || !finite3(angular)) return DSB_ERR_BAD_ARGUMENT;
    DSB_GUARD_BEGIN
    if (b->rb) {
        b->rb->setLinearVelocity(btVector3(linear[0], linear[1], linear[2]));
        b->rb->setAngularVelocity(btVector3(angular[0], angular[1], angular[2]));
        return DSB_OK;
    }
    b->mb->setBaseVel(btVector3(linear[0], linear[1], linear[2]));
    b->mb->setBaseOmega(btVector3(angular[0], angular[1], angular[2]));
    sync_after_reset(w, b->mb);
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_get_state(const dsb_world* w, int32_t id, dsb_state* out) {
    if (!w || !out) return DSB_ERR_NULL;
    const Body* b = w->body(id);
    if (!b) return DSB_ERR_BAD_BODY;
    DSB_GUARD_BEGIN
    // processRequestActualStateCommand: the orientation goes through a
    // quaternion -> matrix -> quaternion round trip.
    btTransform tr;
    tr.setOrigin(b->position());
    tr.setRotation(b->orientation());
    btQuaternion q = tr.getRotation();
    btVector3 v = b->linear_velocity();
    btVector3 om = b->angular_velocity();
    for (int k = 0; k < 3; ++k) out->pose.position[k] = tr.getOrigin()[k];
    for (int k = 0; k < 4; ++k) out->pose.orientation[k] = q[k];
    for (int k = 0; k < 3; ++k) out->linear_velocity[k] = v[k];
    for (int k = 0; k < 3; ++k) out->angular_velocity[k] = om[k];
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_contact_count(const dsb_world* w, int32_t id, int32_t* out) {
    if (!w || !out) return DSB_ERR_NULL;
    const Body* b = w->body(id);
    if (!b) return DSB_ERR_BAD_BODY;
    DSB_GUARD_BEGIN
    btDispatcher* dispatcher = w->world->getDispatcher();
    int n = dispatcher->getNumManifolds();
    int32_t count = 0;
    for (int i = 0; i < n; ++i) {
        const btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
        if (m->getBody0() == b->object() || m->getBody1() == b->object()) count += m->getNumContacts();
    }
    *out = count;
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_contacts(const dsb_world* w, int32_t id, dsb_contact* buf, size_t cap, size_t* n_total) {
    if (!w || !n_total || (!buf && cap > 0)) return DSB_ERR_NULL;
    const Body* b = w->body(id);
    if (!b) return DSB_ERR_BAD_BODY;
    DSB_GUARD_BEGIN
    auto index_of = [w](const btCollisionObject* o) -> int32_t {
        for (size_t i = 0; i < w->bodies.size(); ++i)
            if (w->bodies[i].live() && w->bodies[i].object() == o) return static_cast<int32_t>(i);
        return -1;
    };
    btDispatcher* dispatcher = w->world->getDispatcher();
    int n = dispatcher->getNumManifolds();
    size_t total = 0;
    for (int i = 0; i < n; ++i) {
        const btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
        bool swap;
        if (m->getBody0() == b->object())
            swap = false;
        else if (m->getBody1() == b->object())
            swap = true;
        else
            continue;
        const btCollisionObject* other = swap ? m->getBody0() : m->getBody1();
        for (int p = 0; p < m->getNumContacts(); ++p, ++total) {
            if (total >= cap) continue;
            const btManifoldPoint& pt = m->getContactPoint(p);
            dsb_contact& c = buf[total];
            c.body_a = id;
            c.body_b = index_of(other);
            for (int k = 0; k < 3; ++k) {
                c.normal_on_b[k] = swap ? -pt.m_normalWorldOnB[k] : pt.m_normalWorldOnB[k];
                c.position_on_a[k] = swap ? pt.getPositionWorldOnB()[k] : pt.getPositionWorldOnA()[k];
                c.position_on_b[k] = swap ? pt.getPositionWorldOnA()[k] : pt.getPositionWorldOnB()[k];
            }
            c.distance = pt.getDistance();
            c.normal_impulse = pt.getAppliedImpulse();
        }
    }
    *n_total = total;
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_max_linear_speed(const dsb_world* w, double* out) {
    if (!w || !out) return DSB_ERR_NULL;
    DSB_GUARD_BEGIN
    double best = 0;
    for (const Body& b : w->bodies) {
        if (!b.live() || !b.dynamic) continue;
        double s = norm3(b.linear_velocity());
        if (!(s <= best)) best = s;  // NaN propagates
    }
    *out = best;
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_mass_properties(const dsb_world* w, int32_t id, double* mass, double inertia[3]) {
    if (!w || !mass || !inertia) return DSB_ERR_NULL;
    const Body* b = w->body(id);
    if (!b) return DSB_ERR_BAD_BODY;
    DSB_GUARD_BEGIN
    if (b->rb) {
        *mass = b->rb->getMass();
        btVector3 i3 = b->rb->getLocalInertia();
        for (int k = 0; k < 3; ++k) inertia[k] = i3[k];
        return DSB_OK;
    }
    *mass = b->mb->getBaseMass();
    const btVector3& i3 = b->mb->getBaseInertia();
    for (int k = 0; k < 3; ++k) inertia[k] = i3[k];
    return DSB_OK;
    DSB_GUARD_END
}

dsb_status dsb_world_slot_count(const dsb_world* w, int32_t* out) {
    if (!w || !out) return DSB_ERR_NULL;
    *out = static_cast<int32_t>(w->bodies.size());
    return DSB_OK;
}

}  // extern "C"
