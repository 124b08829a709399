#include "worker/physics/world.h"

#include <btBulletDynamicsCommon.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "worker/physics/joint_limit.h"

namespace qdfleet {

namespace {

// Collision groups: the robot touches the static world only (gym models have no
// self-collision).
constexpr int kRobotGroup = 1 << 1;
constexpr int kStaticGroup = 1 << 0;

btVector3 bt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }

btQuaternion bt(const Eigen::Quaterniond& q) { return btQuaternion(q.x(), q.y(), q.z(), q.w()); }

// A body's link frame: origin at the COM, axes along the principal axes of inertia (the
// world axes when the inertia is already diagonal there).
struct LinkFrame {
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rot = Eigen::Quaterniond::Identity();  // link frame -> world
  Eigen::Vector3d inertia = Eigen::Vector3d::Zero();        // principal moments
};

LinkFrame link_frame(const Body& body, bool armature_in_joint_space) {
  const MassProperties p = mass_properties(body);
  LinkFrame f;
  f.mass = p.mass;
  f.com = p.com;
  // MuJoCo's joint armature (rotor inertia) has no btMultiBody counterpart; it is added to
  // the link's inertia about the joint axis.
  const Eigen::Vector3d u = body.joint_axis.normalized();
  const double armature = armature_in_joint_space ? 0.0 : body.armature;
  const Eigen::Matrix3d I = p.inertia + armature * u * u.transpose();
  const double off = std::abs(I(0, 1)) + std::abs(I(0, 2)) + std::abs(I(1, 2));
  if (off <= 1e-12 * I.trace()) {
    f.inertia = I.diagonal();
    return f;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(I);
  Eigen::Matrix3d R = eig.eigenvectors();
  if (R.determinant() < 0) R.col(2) = -R.col(2);
  f.rot = Eigen::Quaterniond(R).normalized();
  f.inertia = eig.eigenvalues();
  return f;
}

// The collision shape of a one-geom body whose geom sits on the link frame's origin and
// axes, or nullptr.
btCollisionShape* direct_shape(const Body& body, const LinkFrame& f,
                               std::vector<std::unique_ptr<btCollisionShape>>& owned) {
  if (body.geoms.size() != 1) return nullptr;
  const Geom& g = body.geoms[0];
  const Eigen::Quaterniond inv = f.rot.inverse();
  if ((inv * (0.5 * (g.from + g.to) - f.com)).norm() > 1e-12) return nullptr;
  std::unique_ptr<btCollisionShape> shape;
  switch (g.type) {
    case Geom::Type::kCapsule: {
      const Eigen::Vector3d u = inv * ((g.to - g.from) / g.length());
      int k = 0;
      if (u.cwiseAbs().maxCoeff(&k) < 1 - 1e-12) return nullptr;
      if (k == 0) shape = std::make_unique<btCapsuleShapeX>(g.radius, g.length());
      if (k == 1) shape = std::make_unique<btCapsuleShape>(g.radius, g.length());
      if (k == 2) shape = std::make_unique<btCapsuleShapeZ>(g.radius, g.length());
      break;
    }
    case Geom::Type::kSphere:
      shape = std::make_unique<btSphereShape>(g.radius);
      break;
    case Geom::Type::kBox:
      if (f.rot.angularDistance(Eigen::Quaterniond::Identity()) > 1e-12) return nullptr;
      shape = std::make_unique<btBoxShape>(bt(g.half_extents));
      shape->setMargin(0.001);
      break;
  }
  owned.push_back(std::move(shape));
  return owned.back().get();
}

// A compound of the body's geoms placed in its link frame.
btCollisionShape* compound_shape(const Body& body, const LinkFrame& f,
                                 std::vector<std::unique_ptr<btCollisionShape>>& owned) {
  const Eigen::Quaterniond inv = f.rot.inverse();
  auto compound = std::make_unique<btCompoundShape>();
  for (const Geom& g : body.geoms) {
    std::unique_ptr<btCollisionShape> shape;
    btTransform tr;
    tr.setIdentity();
    tr.setOrigin(bt(inv * (0.5 * (g.from + g.to) - f.com)));
    switch (g.type) {
      case Geom::Type::kCapsule: {
        shape = std::make_unique<btCapsuleShapeX>(g.radius, g.length());
        const Eigen::Vector3d u = inv * ((g.to - g.from) / g.length());
        tr.setRotation(shortestArcQuat(btVector3(1, 0, 0), bt(u)));
        break;
      }
      case Geom::Type::kSphere:
        shape = std::make_unique<btSphereShape>(g.radius);
        break;
      case Geom::Type::kBox:
        shape = std::make_unique<btBoxShape>(bt(g.half_extents));
        shape->setMargin(0.001);
        tr.setRotation(bt(inv));
        break;
    }
    compound->addChildShape(tr, shape.get());
    owned.push_back(std::move(shape));
  }
  owned.push_back(std::move(compound));
  return owned.back().get();
}

}  // namespace

struct PhysicsWorld::Impl {
  btDefaultCollisionConfiguration collision_config;
  btCollisionDispatcher dispatcher{&collision_config};
  btSimpleBroadphase broadphase{64};
  btMultiBodyConstraintSolver solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;

  btStaticPlaneShape ground_shape{btVector3(0, 0, 1), 0};
  btCollisionObject ground;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> obstacles;

  std::unique_ptr<btMultiBody> mb;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<JointLimit>> limits;
  std::vector<std::unique_ptr<btMultiBodyJointMotor>> motors;

  int link_offset = 0;           // multibody link of joint j = j + link_offset
  std::vector<int> foot_of_link;  // -1 or the foot index
  btVector3 rest_base_pos;
  btQuaternion rest_world_to_base;
  std::vector<double> torques;

  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;

  Impl() {
    world = std::make_unique<btMultiBodyDynamicsWorld>(&dispatcher, &broadphase, &solver,
                                                       &collision_config);
  }

  void update_transforms() {
    mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
  }
};

PhysicsWorld::PhysicsWorld(RobotModel model, WorldOptions options)
    : model_(std::move(model)), options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  if (model_.bodies.empty()) throw std::invalid_argument("PhysicsWorld: robot without bodies");
  w.world->setGravity(btVector3(0, 0, -9.81));
  w.world->getSolverInfo().m_splitImpulse = 0;

  w.ground.setCollisionShape(&w.ground_shape);
  w.ground.setFriction(1.0);
  w.world->addCollisionObject(&w.ground, kStaticGroup, kRobotGroup);
  for (const auto& c : options_.obstacles) {
    const Eigen::Vector3d axis = c.b - c.a;
    const double len = axis.norm();
    auto shape = std::make_unique<btCapsuleShapeX>(c.radius, len);
    auto obj = std::make_unique<btCollisionObject>();
    btTransform tr;
    tr.setIdentity();
    tr.setOrigin(bt(0.5 * (c.a + c.b)));
    tr.setRotation(shortestArcQuat(btVector3(1, 0, 0), bt(axis / len)));
    obj->setWorldTransform(tr);
    obj->setCollisionShape(shape.get());
    obj->setFriction(1.0);
    w.world->addCollisionObject(obj.get(), kStaticGroup, kRobotGroup);
    w.shapes.push_back(std::move(shape));
    w.obstacles.push_back(std::move(obj));
  }

  // Link frames of all bodies.
  const int nb = static_cast<int>(model_.bodies.size());
  std::vector<LinkFrame> frames(nb);
  for (int i = 0; i < nb; ++i) {
    frames[i] = link_frame(model_.bodies[i], options_.armature_servos);
    if (i > 0 && !(model_.bodies[i].parent >= 0 && model_.bodies[i].parent < i))
      throw std::invalid_argument("PhysicsWorld: parents must precede children");
  }

  const bool planar = model_.root == RobotModel::Root::kPlanar;
  w.link_offset = planar ? 3 : 0;
  const int num_links = model_.num_joints() + w.link_offset;
  // Planar: fixed base at the world origin, links 0 (slide x), 1 (slide z), 2 (hinge y,
  // carries the root body), then the joints. Free: the root body is the base.
  const LinkFrame& rf = frames[0];
  if (planar) {
    w.mb = std::make_unique<btMultiBody>(num_links, 0.0, btVector3(0, 0, 0), true, false);
    w.mb->setBasePos(btVector3(0, 0, 0));
    w.mb->setWorldToBaseRot(btQuaternion::getIdentity());
    const btVector3 origin = bt(model_.root_origin);
    const double dm = 1e-3, di = 1e-6;  // dummy links of the slides
    w.mb->setupPrismatic(0, dm, btVector3(di, di, di), -1, btQuaternion::getIdentity(),
                         btVector3(1, 0, 0), origin, btVector3(0, 0, 0), true);
    w.mb->setupPrismatic(1, dm, btVector3(di, di, di), 0, btQuaternion::getIdentity(),
                         btVector3(0, 0, 1), btVector3(0, 0, 0), btVector3(0, 0, 0), true);
    const Eigen::Quaterniond inv = rf.rot.inverse();
    w.mb->setupRevolute(2, rf.mass, bt(rf.inertia), 1, bt(inv), bt(inv * Eigen::Vector3d::UnitY()),
                        btVector3(0, 0, 0), bt(inv * (rf.com - model_.root_origin)), true);
  } else {
    w.mb = std::make_unique<btMultiBody>(num_links, rf.mass, bt(rf.inertia), false, false);
    w.mb->setBasePos(bt(rf.com));
    w.mb->setWorldToBaseRot(bt(rf.rot.inverse()));
  }
  auto link_of_body = [&](int b) { return b == 0 ? (planar ? 2 : -1) : b - 1 + w.link_offset; };
  for (int b = 1; b < nb; ++b) {
    const Body& body = model_.bodies[b];
    const LinkFrame& f = frames[b];
    const LinkFrame& pf = frames[body.parent];
    const Eigen::Quaterniond inv = f.rot.inverse();
    const Eigen::Quaterniond rot_parent_to_this = inv * pf.rot;
    w.mb->setupRevolute(link_of_body(b), f.mass, bt(f.inertia), link_of_body(body.parent),
                        bt(rot_parent_to_this), bt(inv * body.joint_axis.normalized()),
                        bt(pf.rot.inverse() * (body.joint_anchor - pf.com)),
                        bt(inv * (f.com - body.joint_anchor)), true);
  }
  w.mb->finalizeMultiDof();
  w.mb->setLinearDamping(0);
  w.mb->setAngularDamping(0);
  w.mb->setHasSelfCollision(false);
  w.mb->setCanSleep(false);
  w.mb->setMaxCoordinateVelocity(options_.max_coordinate_speed);
  w.world->addMultiBody(w.mb.get());
  w.rest_base_pos = w.mb->getBasePos();
  w.rest_world_to_base = w.mb->getWorldToBaseRot();

  // Colliders: a body of one geom centred on its link frame (a capsule along a link axis, a
  // sphere, an axis-aligned box) uses that shape itself, any other body a compound shape
  // with the geoms placed in the link frame. Both collide alike; the compound costs an extra
  // dispatch and bounding box per pair and step. Light links without geoms get no collider.
  w.foot_of_link.assign(num_links + 1, -1);
  for (size_t i = 0; i < model_.feet.size(); ++i)
    w.foot_of_link[link_of_body(model_.feet[i]) + 1] = static_cast<int>(i);
  for (int b = 0; b < nb; ++b) {
    const Body& body = model_.bodies[b];
    if (body.geoms.empty()) continue;
    btCollisionShape* shape = direct_shape(body, frames[b], w.shapes);
    if (shape == nullptr) shape = compound_shape(body, frames[b], w.shapes);
    const int link = link_of_body(b);
    auto col = std::make_unique<btMultiBodyLinkCollider>(w.mb.get(), link);
    col->setCollisionShape(shape);
    col->setFriction(body.friction);
    w.world->addCollisionObject(col.get(), kRobotGroup, kStaticGroup);
    if (link < 0)
      w.mb->setBaseCollider(col.get());
    else
      w.mb->getLink(link).m_collider = col.get();
    w.colliders.push_back(std::move(col));
  }

  // Joint limits, and servos when asked for.
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Body& body = model_.bodies[j + 1];
    const int link = j + w.link_offset;
    auto lim = std::make_unique<JointLimit>(w.mb.get(), link, body.lower, body.upper);
    w.world->addMultiBodyConstraint(lim.get());
    w.limits.push_back(std::move(lim));
    if (options_.position_servos) {
      auto motor = std::make_unique<btMultiBodyJointMotor>(
          w.mb.get(), link, 0.0, options_.servo_max_torque * options_.dt);
      motor->setPositionTarget(0.0, options_.servo_gain);
      motor->setVelocityTarget(0.0, 1.0);
      w.world->addMultiBodyConstraint(motor.get());
      w.motors.push_back(std::move(motor));
    } else if (options_.armature_servos) {
      auto motor = std::make_unique<btMultiBodyJointMotor>(w.mb.get(), link, 0.0, body.gear * options_.dt);
      motor->setPositionTarget(0.0, 0.0);
      motor->setVelocityTarget(0.0, 1.0);
      w.world->addMultiBodyConstraint(motor.get());
      w.motors.push_back(std::move(motor));
    }
  }
  w.torques.assign(model_.num_joints(), 0.0);
  reset();
}

PhysicsWorld::~PhysicsWorld() {
  Impl& w = *impl_;
  for (auto& m : w.motors) w.world->removeMultiBodyConstraint(m.get());
  for (auto& l : w.limits) w.world->removeMultiBodyConstraint(l.get());
  for (auto& c : w.colliders) w.world->removeCollisionObject(c.get());
  w.world->removeMultiBody(w.mb.get());
  for (auto& o : w.obstacles) w.world->removeCollisionObject(o.get());
  w.world->removeCollisionObject(&w.ground);
}

void PhysicsWorld::reset(const double* q, const double* qd) {
  Impl& w = *impl_;
  btMultiBody& mb = *w.mb;
  mb.setBasePos(w.rest_base_pos);
  mb.setWorldToBaseRot(w.rest_world_to_base);
  mb.setBaseVel(btVector3(0, 0, 0));
  mb.setBaseOmega(btVector3(0, 0, 0));
  for (int i = 0; i < mb.getNumLinks(); ++i) {
    mb.setJointPos(i, 0.0);
    mb.setJointVel(i, 0.0);
  }
  for (int j = 0; j < num_joints(); ++j) {
    const Body& body = model_.bodies[j + 1];
    const double pos = q ? q[j] : 0.0;
    mb.setJointPos(j + w.link_offset, std::clamp(pos, body.lower, body.upper));
    mb.setJointVel(j + w.link_offset, qd ? qd[j] : 0.0);
  }
  mb.clearForcesAndTorques();
  mb.clearConstraintForces();
  w.update_transforms();
  // Forget every contact: pairs, their algorithms and manifolds, and warm-start data.
  btOverlappingPairCache* cache = w.broadphase.getOverlappingPairCache();
  btCollisionObjectArray& objects = w.world->getCollisionObjectArray();
  for (int i = 0; i < objects.size(); ++i) {
    objects[i]->setInterpolationWorldTransform(objects[i]->getWorldTransform());
    objects[i]->setHitFraction(1.0);
    if (objects[i]->getBroadphaseHandle())
      cache->removeOverlappingPairsContainingProxy(objects[i]->getBroadphaseHandle(),
                                                   &w.dispatcher);
  }
  w.solver.reset();
  for (auto& m : w.motors) {
    if (options_.armature_servos) m->setVelocityTarget(0.0, 1.0);
    else m->setPositionTarget(0.0, options_.servo_gain);
  }
  std::fill(w.torques.begin(), w.torques.end(), 0.0);
}

void PhysicsWorld::set_torques(const double* tau) {
  std::copy(tau, tau + num_joints(), impl_->torques.begin());
}

void PhysicsWorld::set_position_targets(const double* q) {
  for (size_t j = 0; j < impl_->motors.size(); ++j)
    impl_->motors[j]->setPositionTarget(q[j], options_.servo_gain);
}

void PhysicsWorld::set_velocity_targets(const double* qd) {
  for (size_t j = 0; j < impl_->motors.size(); ++j) impl_->motors[j]->setVelocityTarget(qd[j], 1.0);
}

void PhysicsWorld::step() {
  Impl& w = *impl_;
  w.mb->clearForcesAndTorques();
  if (w.motors.empty())
    for (int j = 0; j < num_joints(); ++j) w.mb->addJointTorque(j + w.link_offset, w.torques[j]);
  // maxSubSteps = 0: exactly one step of dt, no interpolation clock.
  w.world->stepSimulation(options_.dt, 0, options_.dt);
}

double PhysicsWorld::joint_pos(int j) const { return impl_->mb->getJointPos(j + impl_->link_offset); }
double PhysicsWorld::joint_vel(int j) const { return impl_->mb->getJointVel(j + impl_->link_offset); }

double PhysicsWorld::planar_q(int k) const { return impl_->mb->getJointPos(k); }
double PhysicsWorld::planar_qd(int k) const { return impl_->mb->getJointVel(k); }

Eigen::Vector3d PhysicsWorld::root_position() const {
  const btMultiBody& mb = *impl_->mb;
  if (model_.root == RobotModel::Root::kPlanar)
    return model_.root_origin + Eigen::Vector3d(mb.getJointPos(0), 0, mb.getJointPos(1));
  const btVector3& p = mb.getBasePos();
  return {p.x(), p.y(), p.z()};
}

Eigen::Vector3d PhysicsWorld::com_position() const {
  const btMultiBody& mb = *impl_->mb;
  // Link frames sit at the links' centres of mass (link_frame).
  btVector3 sum = mb.getBaseMass() * mb.getBasePos();
  btScalar mass = mb.getBaseMass();
  for (int i = 0; i < mb.getNumLinks(); ++i) {
    sum += mb.getLinkMass(i) * mb.localPosToWorld(i, btVector3(0, 0, 0));
    mass += mb.getLinkMass(i);
  }
  sum /= mass;
  return {sum.x(), sum.y(), sum.z()};
}

Eigen::Vector4d PhysicsWorld::root_quaternion() const {
  const btMultiBody& mb = *impl_->mb;
  btQuaternion q;
  if (model_.root == RobotModel::Root::kPlanar)
    q = mb.getLink(2).m_cachedWorldTransform.getRotation();
  else
    q = mb.getWorldToBaseRot().inverse();
  return {q.w(), q.x(), q.y(), q.z()};
}

Eigen::Vector3d PhysicsWorld::root_velocity() const {
  const btMultiBody& mb = *impl_->mb;
  if (model_.root == RobotModel::Root::kPlanar)
    return {mb.getJointVel(0), 0, mb.getJointVel(1)};
  const btVector3 v = mb.getBaseVel();
  return {v.x(), v.y(), v.z()};
}

Eigen::Vector3d PhysicsWorld::root_angular_velocity() const {
  const btMultiBody& mb = *impl_->mb;
  if (model_.root == RobotModel::Root::kPlanar) return {0, mb.getJointVel(2), 0};
  const btVector3 w = mb.getBaseOmega();
  return {w.x(), w.y(), w.z()};
}

void PhysicsWorld::foot_contacts(uint8_t* contact) const {
  const Impl& w = *impl_;
  std::fill(contact, contact + model_.feet.size(), 0);
  const int n = w.dispatcher.getNumManifolds();
  for (int i = 0; i < n; ++i) {
    const btPersistentManifold* m =
        const_cast<btCollisionDispatcher&>(w.dispatcher).getManifoldByIndexInternal(i);
    const btCollisionObject* other;
    if (m->getBody0() == &w.ground)
      other = m->getBody1();
    else if (m->getBody1() == &w.ground)
      other = m->getBody0();
    else
      continue;
    const btMultiBodyLinkCollider* col = btMultiBodyLinkCollider::upcast(other);
    if (col == nullptr) continue;
    const int foot = w.foot_of_link[col->m_link + 1];
    if (foot < 0) continue;
    for (int k = 0; k < m->getNumContacts(); ++k)
      if (m->getContactPoint(k).getDistance() < options_.contact_distance) contact[foot] = 1;
  }
}

bool PhysicsWorld::sane() const {
  const btMultiBody& mb = *impl_->mb;
  const btVector3& p = mb.getBasePos();
  const btVector3 v = mb.getBaseVel();
  const btVector3 om = mb.getBaseOmega();
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(p[k]) || !std::isfinite(v[k]) || !std::isfinite(om[k])) return false;
  if (v.length() > options_.max_root_speed || om.length() > options_.max_root_spin) return false;
  const btQuaternion& q = mb.getWorldToBaseRot();
  if (!std::isfinite(q.w()) || !std::isfinite(q.x()) || !std::isfinite(q.y()) ||
      !std::isfinite(q.z()))
    return false;
  for (int i = 0; i < mb.getNumLinks(); ++i) {
    const double qi = mb.getJointPos(i), vi = mb.getJointVel(i);
    if (!std::isfinite(qi) || !std::isfinite(vi)) return false;
    if (std::abs(vi) > options_.max_joint_speed) return false;
  }
  const Eigen::Vector3d r = root_position();
  if (!(r.z() > -1.0 && r.z() < 20.0)) return false;
  return true;
}

btMultiBody* PhysicsWorld::multibody() { return impl_->mb.get(); }

}  // namespace qdfleet
