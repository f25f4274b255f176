#include "pinbridge.hpp"

#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/kinematics.hpp"

namespace pinbridge
{
  casadi::Function frame_placement(const ADModel & ad_model, pinocchio::FrameIndex frame_id)
  {
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq);
    pinocchio::framesForwardKinematics(ad_model, ad_data, to_eigen(q));
    const auto & oMf = ad_data.oMf[frame_id];
    return casadi::Function(
      "frame_placement", {q}, {to_casadi(oMf.translation()), to_casadi(oMf.rotation())}, {"q"},
      {"p", "R"});
  }

  casadi::Function frame_jacobian(const ADModel & ad_model, pinocchio::FrameIndex frame_id)
  {
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq);
    ADMatrix J = ADMatrix::Zero(6, ad_model.nv);
    pinocchio::computeFrameJacobian(
      ad_model, ad_data, to_eigen(q), frame_id, pinocchio::LOCAL_WORLD_ALIGNED, J);
    return casadi::Function("frame_jacobian", {q}, {to_casadi(J)}, {"q"}, {"J"});
  }
} // namespace pinbridge
