#include "worker/physics/joint_limit.h"

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

namespace qdfleet {

void JointLimit::finalizeMultiDof() {
  allocateJacobiansMultiDof();
  const int dof = 6 + m_bodyA->getLink(m_linkA).m_dofOffset;
  jacobianA(0)[dof] = 1;   // q - lower >= 0
  jacobianA(1)[dof] = -1;  // upper - q >= 0
  m_numDofsFinalized = m_jacSizeBoth;
}

int JointLimit::getIslandIdA() const {
  if (const btMultiBodyLinkCollider* col = m_bodyA->getBaseCollider()) return col->getIslandTag();
  for (int i = 0; i < m_bodyA->getNumLinks(); ++i)
    if (m_bodyA->getLink(i).m_collider) return m_bodyA->getLink(i).m_collider->getIslandTag();
  return -1;
}

void JointLimit::createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                                      const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  const double q = m_bodyA->getJointPos(m_linkA);
  setPosition(0, q - lower_);
  setPosition(1, upper_ - q);
  const btVector3 zero(0, 0, 0);
  for (int r = 0; r < 2; ++r) {
    const double penetration = getPosition(r);
    if (penetration > 0) continue;  // inside the range on this side
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    row.m_orgConstraint = this;
    row.m_orgDofIndex = r;
    row.m_multiBodyA = m_bodyA;
    row.m_multiBodyB = nullptr;
    row.m_solverBodyIdA = data.m_fixedBodyId;
    row.m_solverBodyIdB = data.m_fixedBodyId;
    row.m_relpos1CrossNormal = row.m_contactNormal1 = zero;
    row.m_relpos2CrossNormal = row.m_contactNormal2 = zero;
    row.m_angularComponentA = row.m_angularComponentB = zero;
    const double rel_vel = fillMultiBodyConstraint(row, data, jacobianA(r), nullptr, zero, zero,
                                                   zero, zero, 0, info, 0, m_maxAppliedImpulse);
    // Split impulse is off in these worlds: position and velocity errors share the rhs.
    const double positional = -penetration * info.m_erp / info.m_timeStep;
    row.m_rhs = (positional - rel_vel) * row.m_jacDiagABInv;
    row.m_rhsPenetration = 0;
  }
}

}  // namespace qdfleet
