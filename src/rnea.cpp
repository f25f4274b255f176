#include "pinbridge.hpp"

#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"

namespace pinbridge
{
  casadi::Function rnea(const ADModel & ad_model)
  {
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq), v = SX::sym("v", ad_model.nv);
    SX a = SX::sym("a", ad_model.nv);
    pinocchio::rnea(ad_model, ad_data, to_eigen(q), to_eigen(v), to_eigen(a));
    return casadi::Function(
      "rnea", {q, v, a}, {to_casadi(ad_data.tau)}, {"q", "v", "a"}, {"tau"});
  }

  casadi::Function rnea_wrench(const ADModel & ad_model, pinocchio::FrameIndex frame_id)
  {
    using Force = pinocchio::ForceTpl<SX>;
    using SE3 = pinocchio::SE3Tpl<SX>;
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq), v = SX::sym("v", ad_model.nv);
    SX a = SX::sym("a", ad_model.nv), w = SX::sym("w", 6);
    const ADVector q_e = to_eigen(q), w_e = to_eigen(w);

    // The wrench acts at the frame origin with root-frame axes.  Express it in the local frame
    // of the frame's parent joint, which is what rnea's fext holds.
    pinocchio::forwardKinematics(ad_model, ad_data, q_e);
    const auto & frame = ad_model.frames[frame_id];
    const SE3 oMf = ad_data.oMi[frame.parentJoint] * frame.placement;
    const SE3 oMlwa(SE3::Matrix3::Identity(), oMf.translation());
    const SE3 iMlwa = ad_data.oMi[frame.parentJoint].actInv(oMlwa);
    pinocchio::container::aligned_vector<Force> fext(ad_model.njoints, Force::Zero());
    fext[frame.parentJoint] = iMlwa.act(Force(w_e.head<3>(), w_e.tail<3>()));

    pinocchio::rnea(ad_model, ad_data, q_e, to_eigen(v), to_eigen(a), fext);
    return casadi::Function(
      "rnea_wrench", {q, v, a, w}, {to_casadi(ad_data.tau)}, {"q", "v", "a", "w"}, {"tau"});
  }
} // namespace pinbridge
