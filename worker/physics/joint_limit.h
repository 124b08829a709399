// A hinge joint's range as a constraint of Bullet's multibody solver.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>

namespace qdfleet {

// A hinge's range as a one-sided joint-space constraint on one multibody. Bullet's
// btMultiBodyJointLimitConstraint makes the same rows (a row only for a side at or past its
// bound, velocity error plus erp times the penetration), but names the robot as both of its
// bodies with the upper row's jacobian on the second one, so every row pays two
// unit-impulse responses in the setup and two delta-velocity updates per solver iteration,
// one of them on an all-zero jacobian. Here the second body is the fixed solver body.
class JointLimit : public btMultiBodyConstraint {
 public:
  JointLimit(btMultiBody* body, int link, double lower, double upper)
      : btMultiBodyConstraint(body, nullptr, link, -1, 2, true, MULTIBODY_CONSTRAINT_LIMIT),
        lower_(lower),
        upper_(upper) {}

  void finalizeMultiDof() override;
  int getIslandIdA() const override;
  int getIslandIdB() const override { return getIslandIdA(); }
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;
  void debugDraw(btIDebugDraw*) override {}

 private:
  double lower_, upper_;
};

}  // namespace qdfleet
