#include "pinbridge.hpp"

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"

namespace pinbridge
{
  casadi::Function aba(const ADModel & ad_model)
  {
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq), v = SX::sym("v", ad_model.nv);
    SX tau = SX::sym("tau", ad_model.nv);
    pinocchio::aba(ad_model, ad_data, to_eigen(q), to_eigen(v), to_eigen(tau));
    return casadi::Function(
      "aba", {q, v, tau}, {to_casadi(ad_data.ddq)}, {"q", "v", "tau"}, {"a"});
  }

  casadi::Function crba(const ADModel & ad_model)
  {
    ADData ad_data = make_data(ad_model);
    SX q = SX::sym("q", ad_model.nq);
    pinocchio::crba(ad_model, ad_data, to_eigen(q));
    // crba fills the upper triangle only.
    ADMatrix M = ad_data.M;
    for (Eigen::Index j = 0; j < M.cols(); ++j)
      for (Eigen::Index i = j + 1; i < M.rows(); ++i)
        M(i, j) = M(j, i);
    return casadi::Function("crba", {q}, {to_casadi(M)}, {"q"}, {"M"});
  }
} // namespace pinbridge
