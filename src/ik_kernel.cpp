// The compiled arm kernel: ocp.arms.ik_qp.inverse_kinematics_qp's whole per-sample loop for one
// arm, all samples in one call (ocp._pinbridge.IKKernel).
//
// The Python module stays the reference and the documentation of the mathematics; this file
// repeats its steps one for one, with the same numbers, so that the two agree to round-off:
// - the pose task's CasADi functions (_PoseRows: error, newton, hessian, rates) arrive
//   serialized from Python, are deserialized once and evaluated through CasADi's numeric C API
//   (the same SX expression graphs, so the same numbers as a call from Python);
// - every QP is a proxsuite dense QP with the Python path's settings (eps_abs 1e-14, eps_rel 0,
//   1000 iterations), warm-started from the previous result and retried cold when the warm
//   start does not end solved (_QP.solve);
// - the margin barrier is barrier.py's _Margin; the Lagrangian Hessian's convexity test is
//   Eigen's SelfAdjointEigenSolver (numpy: eigvalsh); the KKT solves of the rates are a
//   complete orthogonal decomposition (numpy: lstsq; the same minimum-norm solution).
// The kernel raises nothing: it returns a status with the data of a failure, and Python builds
// the same error messages from them as the reference path.
#include <casadi/casadi.hpp>

#include <Eigen/Dense>
#include <proxsuite/proxqp/dense/dense.hpp>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace nb = nanobind;

namespace
{
  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;
  namespace pq = proxsuite::proxqp;

  constexpr double BIG = 1e20; // proxsuite's absent bound (barrier.py: BIG)

  // One deserialized casadi::Function with its work vectors; call() writes every output as a
  // dense column-major matrix (structural zeros filled in).
  class Evaluator
  {
  public:
    explicit Evaluator(const std::string & serialized)
    : f_(casadi::Function::deserialize(serialized))
    , arg_(f_.sz_arg())
    , res_(f_.sz_res())
    , iw_(f_.sz_iw())
    , w_(f_.sz_w())
    {
      for (casadi_int i = 0; i < f_.n_in(); ++i)
        if (!f_.sparsity_in(i).is_dense())
          throw std::invalid_argument("IKKernel: input " + f_.name_in(i) + " of " + f_.name() +
                                      " is not dense");
      for (casadi_int i = 0; i < f_.n_out(); ++i)
      {
        nz_.emplace_back(f_.nnz_out(i));
        out_.emplace_back(Mat::Zero(f_.size1_out(i), f_.size2_out(i)));
      }
      mem_ = f_.checkout();
    }
    ~Evaluator() { f_.release(mem_); }
    Evaluator(const Evaluator &) = delete;
    Evaluator & operator=(const Evaluator &) = delete;

    // Evaluate at the inputs (dense vectors, in order); out(i) is then output i.
    void call(std::initializer_list<const double *> inputs)
    {
      std::fill(arg_.begin(), arg_.end(), nullptr);
      std::copy(inputs.begin(), inputs.end(), arg_.begin());
      std::fill(res_.begin(), res_.end(), nullptr);
      for (std::size_t i = 0; i < nz_.size(); ++i)
        res_[i] = nz_[i].data();
      if (f_(arg_.data(), res_.data(), iw_.data(), w_.data(), mem_))
        throw std::runtime_error("IKKernel: evaluation of " + f_.name() + " failed");
      for (std::size_t i = 0; i < nz_.size(); ++i)
      {
        const casadi::Sparsity & sp = f_.sparsity_out(i);
        const casadi_int *colind = sp.colind(), *row = sp.row();
        Mat & M = out_[i];
        M.setZero();
        for (casadi_int c = 0; c < sp.size2(); ++c)
          for (casadi_int el = colind[c]; el < colind[c + 1]; ++el)
            M(row[el], c) = nz_[i][el];
      }
    }
    const Mat & out(std::size_t i) const { return out_[i]; }

  private:
    casadi::Function f_;
    std::vector<const double *> arg_;
    std::vector<double *> res_;
    std::vector<casadi_int> iw_;
    std::vector<double> w_;
    std::vector<std::vector<double>> nz_;
    std::vector<Mat> out_;
    int mem_ = 0;
  };

  // ik_qp._QP: a dense proxsuite QP of fixed size (box bounds, no general inequality), re-used
  // along the samples with warm starts.
  class BoxQP
  {
  public:
    BoxQP(Eigen::Index n, Eigen::Index n_eq)
    : qp_(n, n_eq, 0, true)
    {
      qp_.settings.eps_abs = 1e-14;
      qp_.settings.eps_rel = 0.0;
      qp_.settings.max_iter = 1000;
      qp_.settings.verbose = false;
    }

    // Solve; false if not solved (x, y, z then undefined).  A warm start that does not end
    // solved is retried cold, as in Python.
    bool solve(const Mat & H, const Vec & g, const Mat & A, const Vec & b, const Vec & lo,
               const Vec & hi)
    {
      if (!(H.allFinite() && g.allFinite() && A.allFinite() && b.allFinite()))
      {
        ready_ = false;
        return false;
      }
      if (ready_)
      {
        qp_.settings.initial_guess = pq::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
        qp_.update(H, g, A, b, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, lo, hi, true);
        qp_.solve();
        if (solved())
          return true;
      }
      qp_.settings.initial_guess = pq::InitialGuessStatus::EQUALITY_CONSTRAINED_INITIAL_GUESS;
      qp_.init(H, g, A, b, proxsuite::nullopt, proxsuite::nullopt, proxsuite::nullopt, lo, hi);
      qp_.solve();
      ready_ = solved();
      return ready_;
    }
    const Vec & x() const { return qp_.results.x; }
    const Vec & y() const { return qp_.results.y; }
    const Vec & z() const { return qp_.results.z; }

  private:
    bool solved() const { return qp_.results.info.status == pq::QPSolverOutput::PROXQP_SOLVED; }
    pq::dense::QP<double> qp_;
    bool ready_ = false;
  };

  // barrier.py's _Margin: beta(q) = sum_j delta_j^2 phi(u_j), phi(u) = (1 - u)^4 / u for u < 1.
  struct Margin
  {
    Vec lower, upper, delta;

    // (d beta/dq, d2 beta/dq2, d3 beta/dq3), each (nq,).
    void derivatives(const Vec & q, Vec & d1, Vec & d2, Vec & d3) const
    {
      const Eigen::Index n = q.size();
      d1.resize(n), d2.resize(n), d3.resize(n);
      for (Eigen::Index j = 0; j < n; ++j)
      {
        const bool on = delta[j] > 0;
        const double d = on ? delta[j] : 1.0;
        const bool lo_side = (q[j] - lower[j]) <= (upper[j] - q[j]);
        double u = lo_side ? (q[j] - lower[j]) / d : (upper[j] - q[j]) / d;
        u = (on && u < 1.0) ? u : 1.0;
        const double s = (lo_side ? 1.0 : -1.0) / d, w = delta[j] * delta[j], a = 1.0 - u;
        const double a2 = a * a, a3 = std::pow(a, 3), a4 = std::pow(a, 4);
        const double u2 = u * u, u3 = std::pow(u, 3), u4 = std::pow(u, 4);
        d1[j] = w * (-4 * a3 / u - a4 / u2) * s;
        d2[j] = w * (12 * a2 / u + 8 * a3 / u2 + 2 * a4 / u3) * (s * s);
        d3[j] = w * (-24 * a / u - 36 * a2 / u2 - 24 * a3 / u3 - 6 * a4 / u4) * std::pow(s, 3);
      }
    }
    // q moved strictly inside the limits.
    Vec interior(const Vec & q) const
    {
      Vec out = q;
      for (Eigen::Index j = 0; j < q.size(); ++j)
        if (delta[j] > 0)
        {
          const double eps = 1e-9 * std::max(delta[j], 1e-300);
          out[j] = std::min(std::max(q[j], lower[j] + eps), upper[j] - eps);
        }
      return out;
    }
    // Fraction-to-the-boundary step bounds.
    void step_bounds(const Vec & q, Vec & lo, Vec & hi) const
    {
      lo.resize(q.size()), hi.resize(q.size());
      for (Eigen::Index j = 0; j < q.size(); ++j)
      {
        const bool on = delta[j] > 0;
        lo[j] = on ? -0.99 * (q[j] - lower[j]) : -BIG;
        hi[j] = on ? 0.99 * (upper[j] - q[j]) : BIG;
      }
    }
  };

  Vec clip(const Vec & q, const Vec & lo, const Vec & hi) { return q.cwiseMax(lo).cwiseMin(hi); }

  // [[G_ff, J_f^T], [J_f, 0]] factored once per sample; solve() is ik_qp._kkt_solve.
  class KKT
  {
  public:
    KKT(const Mat & G, const Mat & J, const Mask & free)
    : free_(free)
    {
      const Eigen::Index nq = G.rows(), s = J.rows();
      for (Eigen::Index j = 0; j < nq; ++j)
        if (free[j])
          idx_.push_back(j);
      const Eigen::Index nf = static_cast<Eigen::Index>(idx_.size());
      Mat K = Mat::Zero(nf + s, nf + s);
      for (Eigen::Index a = 0; a < nf; ++a)
      {
        for (Eigen::Index b = 0; b < nf; ++b)
          K(a, b) = G(idx_[a], idx_[b]);
        K.block(nf, a, s, 1) = J.col(idx_[a]);
        K.block(a, nf, 1, s) = J.col(idx_[a]).transpose();
      }
      cod_.compute(K);
      nq_ = nq;
    }
    // x (nq, 0 off the free joints) and the multipliers mu.
    void solve(const Vec & top, const Vec & bottom, Vec & x, Vec & mu) const
    {
      const Eigen::Index nf = static_cast<Eigen::Index>(idx_.size()), s = bottom.size();
      Vec rhs(nf + s);
      for (Eigen::Index a = 0; a < nf; ++a)
        rhs[a] = top[idx_[a]];
      rhs.tail(s) = bottom;
      const Vec sol = cod_.solve(rhs);
      x = Vec::Zero(nq_);
      for (Eigen::Index a = 0; a < nf; ++a)
        x[idx_[a]] = sol[a];
      mu = sol.tail(s);
    }

  private:
    Mask free_;
    std::vector<Eigen::Index> idx_;
    Eigen::CompleteOrthogonalDecomposition<Mat> cod_;
    Eigen::Index nq_ = 0;
  };

  // Status codes of IKKernel.solve (see its docstring).
  enum Status : int
  {
    OK = 0,
    POSITION_FAILED = 1,
    RATES_QP_FAILED = 2,
    RATES_TOO_FAST = 3
  };

  // The kernel of one arm's pose task in one space (ik_qp._PoseRows).  solve() keeps its state
  // (the QPs, the CasADi work vectors) in the object, which ocp.arms.ik_kernel caches per task;
  // it therefore runs under the GIL, so that two Python threads never share one kernel's state.
  class IKKernel
  {
  public:
    IKKernel(const std::string & error, const std::string & newton, const std::string & hessian,
             const std::string & rates)
    : error_(error), newton_(newton), hessian_(hessian), rates_(rates)
    {
    }

    nb::dict solve(const Vec & t, const RowMat & Y, const RowMat & v_r, const RowMat & a_r,
                   const Vec & q0, const Vec & q_ref, const Vec & lower, const Vec & upper,
                   const Vec & vmax, const Vec & m_lower, const Vec & m_upper,
                   const Vec & m_delta, double tol, double polish_tol)
    {
      const Eigen::Index N = t.size(), nq = q0.size(), s = v_r.cols();
      if (Y.rows() != N || v_r.rows() != N || a_r.rows() != N || a_r.cols() != s)
        throw std::invalid_argument("IKKernel.solve: inconsistent sample counts");
      q_ref_ = q_ref, tol_ = tol, polish_tol_ = polish_tol;
      margin_ = Margin{m_lower, m_upper, m_delta};
      BoxQP newton_qp(nq, s), lm_qp(nq, 0);
      newton_qp_ = &newton_qp, lm_qp_ = &lm_qp;

      nb::dict out;
      RowMat Q(N, nq), LAM(N, s);
      Mask at_lo_all(N * nq), at_hi_all(N * nq);
      Vec q = clip(q0, lower, upper), lam = Vec::Zero(s);
      Vec Yk;
      for (Eigen::Index k = 0; k < N; ++k)
      {
        Yk = Y.row(k).transpose();
        Vec lo = lower, hi = upper;
        if (k > 0)
        {
          const Vec reach = vmax * (t[k] - t[k - 1]);
          lo = lower.cwiseMax(q - reach), hi = upper.cwiseMin(q + reach);
        }
        Vec qn, lamn, z;
        bool ok = k > 0 && polish(q, lam, Yk, lo, hi, qn, lamn);
        if (!ok)
        {
          Vec q_lm = reach_(q, Yk, lo, hi, z);
          ok = polish(q_lm, Vec::Zero(s), Yk, lo, hi, qn, lamn);
          if (!ok)
          {
            out["status"] = int(POSITION_FAILED);
            out["k"] = k;
            out["q"] = q_lm, out["z"] = z, out["lo"] = lo, out["hi"] = hi;
            return out;
          }
        }
        q = qn, lam = lamn;
        Q.row(k) = q.transpose(), LAM.row(k) = lam.transpose();
        for (Eigen::Index j = 0; j < nq; ++j)
        {
          at_lo_all[k * nq + j] = q[j] <= lower[j] + 1e-12;
          at_hi_all[k * nq + j] = q[j] >= upper[j] - 1e-12;
        }
      }

      // The task error and Jacobian at every sample (Python checks the residuals and the
      // singular values), then the rates.
      const Eigen::Index ne = error_.out(0).rows();
      RowMat E(N, ne), JJ(N, s * nq), DQ = RowMat::Zero(N, nq), DDQ = RowMat::Zero(N, nq);
      std::vector<Mat> Js(N), Hcs(N);
      for (Eigen::Index k = 0; k < N; ++k)
      {
        const Vec qk = Q.row(k).transpose();
        Yk = Y.row(k).transpose();
        error_.call({qk.data(), Yk.data()});
        E.row(k) = error_.out(0).reshaped().transpose();
        Js[k] = error_.out(2);
        Eigen::Map<RowMat>(JJ.row(k).data(), s, nq) = Js[k];
      }
      out["q"] = Q, out["E"] = E, out["J"] = JJ;
      out["status"] = int(OK);

      BoxQP qp_v(nq, s);
      Vec d1, d2, d3, dq, dlam, ddq, mu;
      for (Eigen::Index k = 0; k < N; ++k)
      {
        const Vec qk = Q.row(k).transpose(), lamk = LAM.row(k).transpose();
        const Vec vk = v_r.row(k).transpose(), ak = a_r.row(k).transpose();
        const Mat & J = Js[k];
        hessian_.call({qk.data(), lamk.data()});
        const Mat Hc = hessian_.out(0);
        const Mat H = lagrangian_hessian(qk, Hc, J);
        Vec lo(nq), hi(nq);
        Mask held(nq);
        for (Eigen::Index j = 0; j < nq; ++j)
        {
          const bool al = at_lo_all[k * nq + j], ah = at_hi_all[k * nq + j];
          lo[j] = al ? 0.0 : -vmax[j];
          hi[j] = ah ? 0.0 : vmax[j];
          held[j] = al || ah;
        }
        if (!qp_v.solve(H, -J.transpose() * vk, J, vk, lo, hi))
        {
          out["status"] = int(RATES_QP_FAILED), out["k"] = k;
          break;
        }
        Mask free(nq);
        for (Eigen::Index j = 0; j < nq; ++j)
          free[j] = !(held[j] && std::abs(qp_v.x()[j]) < 1e-10);
        margin_.derivatives(qk, d1, d2, d3);
        Mat G = Mat::Identity(nq, nq) + Hc;
        G.diagonal() += d2;
        const KKT kkt(G, J, free);
        kkt.solve(Vec::Zero(nq), vk, dq, dlam);
        rates_.call({qk.data(), lamk.data(), dq.data(), dlam.data()});
        const Vec Jdot_dq = rates_.out(0).reshaped(), c = rates_.out(1).reshaped();
        kkt.solve(-c - d3.cwiseProduct(dq.cwiseProduct(dq)), ak - Jdot_dq, ddq, mu);
        DQ.row(k) = dq.transpose(), DDQ.row(k) = ddq.transpose();
        if ((dq.cwiseAbs().array() > vmax.array() * (1 + 1e-9)).any())
        {
          out["status"] = int(RATES_TOO_FAST), out["k"] = k, out["wanted"] = dq;
          break;
        }
      }
      out["dq"] = DQ, out["ddq"] = DDQ;
      return out;
    }

  private:
    // _Solver.lagrangian_hessian.
    Mat lagrangian_hessian(const Vec & q, const Mat & Hc, const Mat & J) const
    {
      Vec d1, d2, d3;
      margin_.derivatives(q, d1, d2, d3);
      Mat base = Mat::Identity(q.size(), q.size()) + J.transpose() * J;
      base.diagonal() += d2;
      Mat H = base + 0.5 * (Hc + Hc.transpose());
      Eigen::SelfAdjointEigenSolver<Mat> eig(H, Eigen::EigenvaluesOnly);
      if (eig.eigenvalues()[0] <= 1e-9)
        return base;
      return H;
    }

    // _Solver.polish: Newton QPs from q; true with (q_out, lam_out) at closure.
    bool polish(Vec q, Vec lam, const Vec & Y, const Vec & lo, const Vec & hi, Vec & q_out,
                Vec & lam_out, int iters = 60)
    {
      q = margin_.interior(q);
      Vec d1, d2, d3, b_lo, b_hi;
      for (int it = 0; it < iters; ++it)
      {
        newton_.call({q.data(), Y.data(), lam.data()});
        const Vec e_r = newton_.out(0).reshaped();
        const Mat & J = newton_.out(1);
        const Mat H = lagrangian_hessian(q, newton_.out(2), J);
        margin_.derivatives(q, d1, d2, d3);
        const Vec g = q - q_ref_ + d1 + J.transpose() * e_r;
        margin_.step_bounds(q, b_lo, b_hi);
        if (!newton_qp_->solve(H, g, J, -e_r, (lo - q).cwiseMax(b_lo), (hi - q).cwiseMin(b_hi)))
          return false;
        const Vec dq = newton_qp_->x();
        lam = newton_qp_->y();
        q = margin_.interior(clip(q + dq, lo, hi));
        if (dq.cwiseAbs().maxCoeff() < 1e-11 && e_r.cwiseAbs().maxCoeff() < polish_tol_)
        {
          q_out = q, lam_out = lam;
          return true;
        }
      }
      return false;
    }

    // _Solver.reach: Levenberg-Marquardt QPs from q (steps capped at 0.3); returns q, sets z.
    Vec reach_(Vec q, const Vec & Y, const Vec & lo, const Vec & hi, Vec & z, int iters = 300)
    {
      const Eigen::Index nq = q.size();
      double mu = 1e-3;
      z = Vec::Zero(nq);
      error_.call({q.data(), Y.data()});
      Vec e_r = error_.out(1).reshaped();
      Mat J = error_.out(2);
      const Mat A(0, nq);
      const Vec b(0);
      for (int it = 0; it < iters; ++it)
      {
        if (e_r.cwiseAbs().maxCoeff() < tol_ * 1e-3)
          break;
        Mat H = J.transpose() * J;
        H.diagonal().array() += mu + 1e-6;
        const Vec g = J.transpose() * e_r + 1e-6 * (q - q_ref_);
        const Vec step_lo = (lo - q).cwiseMax(-0.3), step_hi = (hi - q).cwiseMin(0.3);
        if (!lm_qp_->solve(H, g, A, b, step_lo, step_hi))
        {
          mu *= 10;
          continue;
        }
        const Vec q_new = clip(q + lm_qp_->x(), lo, hi);
        error_.call({q_new.data(), Y.data()});
        const Vec e_new = error_.out(1).reshaped();
        if (e_new.norm() < e_r.norm())
        {
          q = q_new, e_r = e_new, J = error_.out(2), z = lm_qp_->z();
          mu = std::max(mu / 10, 1e-12);
        }
        else
        {
          mu *= 10;
          if (mu > 1e8)
            break;
        }
      }
      return q;
    }

    Evaluator error_, newton_, hessian_, rates_;
    Vec q_ref_;
    double tol_ = 0, polish_tol_ = 0;
    Margin margin_;
    BoxQP *newton_qp_ = nullptr, *lm_qp_ = nullptr;
  };
} // namespace

namespace pinbridge
{
  void bind_ik_kernel(nb::module_ & m)
  {
    nb::class_<IKKernel>(m, "IKKernel",
                         "inverse_kinematics_qp's per-sample loop for one arm in one space, from\n"
                         "the serialized CasADi functions of its pose task (ik_qp._PoseRows:\n"
                         "error, newton, hessian, rates).")
      .def(nb::init<const std::string &, const std::string &, const std::string &,
                    const std::string &>(),
           nb::arg("error"), nb::arg("newton"), nb::arg("hessian"), nb::arg("rates"))
      .def("solve", &IKKernel::solve, nb::arg("t"), nb::arg("Y"), nb::arg("v_r"),
           nb::arg("a_r"), nb::arg("q0"), nb::arg("q_ref"), nb::arg("lower"), nb::arg("upper"),
           nb::arg("vmax"), nb::arg("margin_lower"), nb::arg("margin_upper"),
           nb::arg("margin_delta"), nb::arg("tol"), nb::arg("polish_tol"),
           "Positions, task errors and Jacobians, rates of all samples.  Returns a dict:\n"
           "status 0 (solved: q, E the full task errors (N, k), J the task Jacobians (N, s*nq)\n"
           "row-major, dq, ddq), 1 (the positions failed at sample k: q and z of the last\n"
           "Levenberg-Marquardt step, the bounds lo and hi there), 2 (the velocity QP failed at\n"
           "sample k) or 3 (dq beyond the velocity limits at sample k: wanted); with 2 and 3,\n"
           "also q, E, J, and dq, ddq up to sample k.");
  }
} // namespace pinbridge
