// Pinocchio's algorithms instantiated with casadi::SX, returned as casadi::Function.
//
// Each builder takes a double model parsed from URDF, casts it to ModelTpl<casadi::SX>, runs one
// algorithm on SX symbols and wraps the result in a named casadi::Function.  The builders are
// spread over several translation units because each SX instantiation of an algorithm takes
// about a minute to compile; the build runs them in parallel.
#pragma once

#include <casadi/casadi.hpp>
#include <casadi/config.h>

#include "pinocchio/autodiff/casadi.hpp"
#include "pinocchio/multibody/model.hpp"
#include "pinocchio/multibody/data.hpp"

#include <string>

namespace pinbridge
{
  // The joints the bridge supports: revolute and prismatic (nq == nv == 1).  Instantiating the
  // algorithms over these 8 types instead of Pinocchio's 25 default ones makes the SX build
  // several times faster.
  template<typename _Scalar, int _Options>
  struct JointCollectionTpl
  {
    typedef _Scalar Scalar;
    static constexpr int Options = _Options;
    typedef boost::variant<
      pinocchio::JointModelRevoluteTpl<Scalar, Options, 0>,
      pinocchio::JointModelRevoluteTpl<Scalar, Options, 1>,
      pinocchio::JointModelRevoluteTpl<Scalar, Options, 2>,
      pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options>,
      pinocchio::JointModelPrismaticTpl<Scalar, Options, 0>,
      pinocchio::JointModelPrismaticTpl<Scalar, Options, 1>,
      pinocchio::JointModelPrismaticTpl<Scalar, Options, 2>,
      pinocchio::JointModelPrismaticUnalignedTpl<Scalar, Options>>
      JointModelVariant;
    typedef boost::variant<
      pinocchio::JointDataRevoluteTpl<Scalar, Options, 0>,
      pinocchio::JointDataRevoluteTpl<Scalar, Options, 1>,
      pinocchio::JointDataRevoluteTpl<Scalar, Options, 2>,
      pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options>,
      pinocchio::JointDataPrismaticTpl<Scalar, Options, 0>,
      pinocchio::JointDataPrismaticTpl<Scalar, Options, 1>,
      pinocchio::JointDataPrismaticTpl<Scalar, Options, 2>,
      pinocchio::JointDataPrismaticUnalignedTpl<Scalar, Options>>
      JointDataVariant;
  };

  using SX = ::casadi::SX;
  using Model = pinocchio::Model;
  using ADModel = pinocchio::ModelTpl<SX, 0, JointCollectionTpl>;
  using ADData = ADModel::Data;
  using ADVector = Eigen::Matrix<SX, Eigen::Dynamic, 1>;
  using ADMatrix = Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic>;

  // Eigen vector of SX scalars holding the entries of the symbolic column `s`.
  inline ADVector to_eigen(const SX & s)
  {
    ADVector out(s.size1());
    for (Eigen::Index i = 0; i < out.size(); ++i)
      out[i] = s(i);
    return out;
  }

  // Dense SX matrix holding the entries of an Eigen expression of SX scalars.
  template<typename Derived>
  SX to_casadi(const Eigen::MatrixBase<Derived> & m)
  {
    SX out = SX::zeros(m.rows(), m.cols());
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j)
        out(i, j) = m(i, j);
    return out;
  }

  // The model with the bridge's joint collection and SX scalars; throws std::invalid_argument
  // naming the first joint of another type.  Defined in model.cpp, with make_data, so that the
  // (slow) SX instantiation of the model's cast and of the Data constructor happens once.
  ADModel to_sx(const Model & model);
  ADData make_data(const ADModel & model);

  // frame_placement(q) -> (p [3], R [3x3]) of frame `frame_id` in the model's root frame.
  casadi::Function frame_placement(const ADModel & model, pinocchio::FrameIndex frame_id);
  // frame_jacobian(q) -> J [6 x nv], LOCAL_WORLD_ALIGNED, rows (linear; angular).
  casadi::Function frame_jacobian(const ADModel & model, pinocchio::FrameIndex frame_id);
  // rnea(q, v, a) -> tau [nv].
  casadi::Function rnea(const ADModel & model);
  // rnea_wrench(q, v, a, w) -> tau [nv]; w = (force; moment) applied TO the robot at the frame
  // origin, in the root frame's axes (LOCAL_WORLD_ALIGNED).
  casadi::Function rnea_wrench(const ADModel & model, pinocchio::FrameIndex frame_id);
  // aba(q, v, tau) -> a [nv].
  casadi::Function aba(const ADModel & model);
  // crba(q) -> M [nv x nv], both triangles filled.
  casadi::Function crba(const ADModel & model);
} // namespace pinbridge
