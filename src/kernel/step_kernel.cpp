// uamqp.step_kernel: the compiled glue of one core IK step (Eigen only, no Pinocchio).
//
// The numpy code is the reference; this is a fast path of the same equations, pinned to it
// at 1e-10 by tests/test_kernel.py. Pinocchio's calls stay in Python (the bindings): the
// kernel reads their outputs (Pinocchio data views and RobotState's preallocated arrays,
// bound once at construction, zero-copy) and writes RobotState's / RowBuilder's arrays in
// place. Equations (docs/spatial.md, uamqp/robot/state.py, uamqp/core/rows.py,
// uamqp/core/momentum_model.py):
//   State: A_B = [[I,0],[[r_G-r_B]x,I]] A_G; [M_bb, M_bm] = J_Bb^T A_B (Eqs. 23-24);
//          H_arm = A_B - the UAV body's own momentum matrix; the weight moments about B.
//   Rows:  p_b = J_Bb^T h, W = M_bb^-1 [M_bm, p_b], G = [S J_e; S_tau R_B^T H_arm[3:]],
//          [A, c] = [G_m - G_b X, G_b v_free] (Eqs. 25, 34 corrected); the min-norm solve
//          (Eqs. 8, 26, 29) through a QR of A^T with cond_2 from R's singular values (the
//          reference uses A's SVD: the same solution and condition number for a full-rank A;
//          a rank-deficient or singular one goes back to the reference), the residuals and
//          the base rate.
//   Rates: the hover PID (uamqp/hover_pid.py SpatialHover) and Eqs. 27-28, 31.
//   integrate_free_flyer: R^3 x SO(3) root, additive joints (uamqp/core/planner.py).
//   Viability: the viable joint box and the step's limit violation (uamqp/qp/viability.py).
//   StepQpKernel: the QP step's KKT shortcut, problem arrays, answer check, status and
//          the polish on an active set (uamqp/qp/formulation.py); pinned by tests/test_kernel_qp.py. Whatever the
//          reference words (a state that is not viable, a rejected answer) or decides on
//          non-finite numbers is handed back to it (the functions return None / false).
//   PlanLoop (ExactStep, QpStep): the planner's whole Euler step composed from the above,
//          one call per run of steps (uamqp/core/planner.py compiled_loop); pinned to the
//          step-by-step route by tests/test_fast_path.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

extern "C" {
#include "api.h"  // DAQP 0.11.0 (src/kernel/daqp)
}

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;
using Eigen::Index;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Strd = Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>;
using MapM = Eigen::Map<Mat, 0, Strd>;

namespace {

// A float64 numpy array of a known shape, viewed by Eigen through its strides (any layout).
struct View {
  py::object keep;  // holds the array (and the Pinocchio data it may view) alive (a default
                   // py::array would allocate an empty numpy array: ~0.3 us per View)
  double* p = nullptr;
  Index r = 0, c = 0, rs = 0, cs = 0;
  MapM m() const { return MapM(p, r, c, Strd(cs, rs)); }
  double& operator()(Index i, Index j = 0) const { return p[i * rs + j * cs]; }
};

// A contiguous vector of the kernel's own (n,) as a View (nothing held).
View column(double* p, Index n) {
  View v;
  v.p = p, v.r = n, v.c = 1, v.rs = 1, v.cs = n;
  return v;
}

// Through the numpy C struct (pybind11's proxies): py::array's dtype()/itemsize() cost
// ~0.3 us per array (a Python attribute lookup), more than the work of most calls here.
View view(const py::handle& obj, Index rows, Index cols, const char* name) {
  PyObject* o = obj.ptr();
  if (!py::detail::npy_api::get().PyArray_Check_(o))
    throw std::invalid_argument(std::string(name) + ": not a numpy array");
  auto* ap = py::detail::array_proxy(o);
  auto* d = py::detail::array_descriptor_proxy(ap->descr);
  if (d->type_num != py::detail::npy_api::NPY_DOUBLE_ || d->byteorder == '>')
    throw std::invalid_argument(std::string(name) + ": dtype must be float64");
  if (!(ap->flags & py::detail::npy_api::NPY_ARRAY_WRITEABLE_))
    throw std::invalid_argument(std::string(name) + ": the array is not writeable");
  View v;
  v.keep = py::reinterpret_borrow<py::object>(obj);
  v.p = reinterpret_cast<double*>(ap->data);
  const Py_intptr_t* shape = ap->dimensions;
  const Py_intptr_t* strides = ap->strides;
  if (ap->nd == 1) {
    if (shape[0] != rows || cols != 1)
      throw std::invalid_argument(std::string(name) + ": expected shape (" + std::to_string(rows) + ",)");
    v.r = rows, v.c = 1, v.rs = strides[0] / 8, v.cs = rows * v.rs;
  } else if (ap->nd == 2) {
    if (shape[0] != rows || shape[1] != cols)
      throw std::invalid_argument(std::string(name) + ": expected shape (" + std::to_string(rows) + ", " +
                                  std::to_string(cols) + ")");
    v.r = rows, v.c = cols, v.rs = strides[0] / 8, v.cs = strides[1] / 8;
  } else {
    throw std::invalid_argument(std::string(name) + ": expected a 1-D or 2-D array");
  }
  return v;
}

Vec3 vec3(const py::handle& obj, const char* name) {
  View v = view(obj, 3, 1, name);
  return Vec3(v(0), v(1), v(2));
}

Mat3 skew(const Vec3& a) {
  Mat3 S;
  S << 0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0;
  return S;
}

py::array_t<double> new_vec(const Vec& x) {
  py::array_t<double> out(x.size());
  double* p = out.mutable_data();
  for (Index i = 0; i < x.size(); ++i) p[i] = x[i];
  return out;
}

// log3(R): the rotation vector of R (accurate near 0 and near pi, through the quaternion).
Vec3 log3(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec() / q.w();  // theta / sin(theta/2) -> 2 / cos(theta/2)
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * q.vec();
}

// RobotState's derived quantities (uamqp/robot/state.py, RobotState.update).
struct State {
  Index nb, nv;
  bool ff;
  Eigen::Matrix<double, 6, 6> SY;  // momentum about B (root-frame axes) per root twist
  Vec3 e_uB;                        // UAV CoG - B, UAV joint frame
  double m, mu, ma, g;
  View Ag, J_B, A_B, M_b, H_arm, com, r_B, R_u, grav;  // grav (9,): arm_com, two moments

  State(Index nb_, Index nv_, bool ff_, const py::handle& SY_, const py::handle& e_uB_, double m_,
        double mu_, double g_, const py::handle& Ag_, const py::handle& J_B_, const py::handle& A_B_,
        const py::handle& M_b_, const py::handle& H_arm_, const py::handle& com_,
        const py::handle& r_B_, const py::handle& R_u_, const py::handle& grav_)
      : nb(nb_), nv(nv_), ff(ff_), m(m_), mu(mu_), ma(m_ - mu_), g(g_) {
    SY = view(SY_, 6, 6, "SY").m();
    e_uB = vec3(e_uB_, "e_uB");
    Ag = view(Ag_, 6, nv, "Ag");
    J_B = view(J_B_, 6, nv, "J_B");
    A_B = view(A_B_, 6, nv, "A_B");
    M_b = view(M_b_, nb, nv, "M_b");
    H_arm = view(H_arm_, 6, nv, "H_arm");
    com = view(com_, 3, 1, "com");
    r_B = view(r_B_, 3, 1, "r_B");
    R_u = view(R_u_, 3, 3, "R_u");
    grav = view(grav_, 9, 1, "grav");
    if (ff && nb != 6) throw std::invalid_argument("State: a free flyer has nb = 6");
  }

  // J_u: the UAV joint's LOCAL Jacobian (6, nv) for a base that is not a free flyer, else None.
  void update(const py::object& J_u) {
    if (ff) return update_core(nullptr);
    if (J_u.is_none()) throw std::invalid_argument("State.update: a non-free-flyer base needs J_u");
    View ju = view(J_u, 6, nv, "J_u");
    update_core(&ju);
  }

  void update_core(const View* ju) {
    auto ag = Ag.m();
    auto a_b = A_B.m();
    Vec3 c(com(0), com(1), com(2)), rb(r_B(0), r_B(1), r_B(2));
    Vec3 d = c - rb;
    a_b.topRows(3) = ag.topRows(3);
    a_b.bottomRows(3).noalias() = ag.bottomRows(3) + skew(d) * ag.topRows(3);  // K_B = K_G + d x L
    M_b.m().noalias() = J_B.m().leftCols(nb).transpose() * a_b;                  // Eqs. 23-24
    Mat3 Ru = R_u.m();
    Eigen::Matrix<double, 6, 6> R6 = Eigen::Matrix<double, 6, 6>::Zero();
    R6.topLeftCorner<3, 3>() = Ru;
    R6.bottomRightCorner<3, 3>() = Ru;
    Mat U;
    if (ff) {
      U = R6 * SY;
    } else {
      U = R6 * (SY * ju->m().leftCols(nb));
    }
    auto h = H_arm.m();
    h = a_b;
    h.leftCols(nb) -= U;
    Vec3 a = Vec3::Zero();
    if (ma > 0) a = (m * d - mu * (Ru * e_uB)) / ma;
    const double wa = ma * g, wm = m * g;
    const double out[9] = {rb[0] + a[0], rb[1] + a[1], rb[2] + a[2], -a[1] * wa, a[0] * wa, 0.0,
                           -d[1] * wm, d[0] * wm, 0.0};
    for (int i = 0; i < 9; ++i) grav(i) = out[i];
  }
};

// RowBuilder.build (uamqp/core/rows.py) and ExactMethod's solve (uamqp/core/methods.py).
struct Rows {
  std::shared_ptr<State> st;
  Index nb, n, n_ee, n_tau, m;
  std::vector<Index> ee_sel, tau_sel;
  View J_e, p_b, W, A, P, R_sel;
  // workspaces, allocated once (the step allocates nothing but its returned arrays)
  Mat G, rhs_w, A_ee, A_all;
  Vec rhs, y, dq, res, base;
  Eigen::LLT<Mat> llt;
  Eigen::PartialPivLU<Mat> lu;
  // the min-norm solve: A^T = Q [R; 0] (Householder), x = Q [R^-T b; 0]; cond_2(A) from the
  // singular values of the square R (the same as A's)
  Mat At_ee, At_all, Rt;
  Vec ypad;
  Eigen::HouseholderQR<Mat> qr_ee, qr_all;
  Eigen::JacobiSVD<Mat, Eigen::NoQRPreconditioner> sv_ee, sv_all;

  Rows(std::shared_ptr<State> s, const py::handle& J_e_, std::vector<Index> ee,
       std::vector<Index> tau, const py::handle& p_b_, const py::handle& W_, const py::handle& A_,
       const py::handle& P_, const py::handle& R_sel_)
      : st(std::move(s)), ee_sel(std::move(ee)), tau_sel(std::move(tau)) {
    nb = st->nb, n = st->nv - st->nb;
    n_ee = (Index)ee_sel.size(), n_tau = (Index)tau_sel.size(), m = n_ee + n_tau;
    for (Index i : ee_sel)
      if (i < 0 || i >= 6) throw std::invalid_argument("Rows: an EE row index outside 0..5");
    for (Index i : tau_sel)
      if (i < 0 || i >= 3) throw std::invalid_argument("Rows: a torque row index outside 0..2");
    J_e = view(J_e_, 6, st->nv, "J_e");
    p_b = view(p_b_, nb, 1, "p_b");
    W = view(W_, nb, n + 1, "W");
    A = view(A_, m, n, "A");
    P = view(P_, m, n + 1, "P");
    R_sel = view(R_sel_, n_tau, 3, "R_sel");
    G.resize(m, st->nv);
    rhs_w.resize(nb, n + 1);
    A_ee.resize(n_ee, n);
    A_all.resize(m, n);
    rhs.resize(m), y.resize(m), dq.resize(n), res.resize(m), base.resize(nb);
    llt = Eigen::LLT<Mat>(nb);
    lu = Eigen::PartialPivLU<Mat>(nb);
    At_ee.resize(n, n_ee), At_all.resize(n, m), ypad.resize(n);
    qr_ee = Eigen::HouseholderQR<Mat>(n, n_ee);
    qr_all = Eigen::HouseholderQR<Mat>(n, m);
    sv_ee = Eigen::JacobiSVD<Mat, Eigen::NoQRPreconditioner>(n_ee, n_ee, 0);
    sv_all = Eigen::JacobiSVD<Mat, Eigen::NoQRPreconditioner>(m, m, 0);
  }

  // Returns false if M_bb was not positive definite (then solved by LU).
  bool build(const py::handle& h_, const py::handle& R_B_) {
    View hv = view(h_, 6, 1, "h");
    View R_B = view(R_B_, 3, 3, "R_B");
    return build_core(hv.p, hv.rs, R_B.m());
  }

  // h: 6 entries at stride hs.
  bool build_core(const double* h, Index hs, const Mat3& R_B) {
    auto J_Bb = st->J_B.m().leftCols(nb);
    auto pb = p_b.m();
    Eigen::Matrix<double, 6, 1> hv;
    for (int i = 0; i < 6; ++i) hv[i] = h[i * hs];
    pb.noalias() = J_Bb.transpose() * hv;  // Eq. 23
    auto Mb = st->M_b.m();
    rhs_w.leftCols(n) = Mb.rightCols(n);
    rhs_w.col(n) = pb;
    llt.compute(Mb.leftCols(nb));
    bool pd = llt.info() == Eigen::Success;
    if (pd) {
      llt.solveInPlace(rhs_w);  // Eq. 24
    } else {
      lu.compute(Mb.leftCols(nb));
      rhs_w = lu.solve(rhs_w).eval();
    }
    W.m() = rhs_w;
    auto je = J_e.m();
    auto rs = R_sel.m();
    for (Index i = 0; i < n_tau; ++i)
      for (int j = 0; j < 3; ++j) rs(i, j) = R_B(j, tau_sel[i]);  // S_tau R_B^T
    for (Index i = 0; i < n_ee; ++i) G.row(i) = je.row(ee_sel[i]);
    if (n_tau) G.bottomRows(n_tau).noalias() = rs * st->H_arm.m().bottomRows(3);
    auto p = P.m();
    p.noalias() = G.leftCols(nb) * rhs_w;
    A.m() = G.rightCols(n) - p.leftCols(n);  // Eq. 25, Eq. 34 corrected
    return pd;
  }

  // build + rhs + min-norm solve (SVD) + residuals + base rate of gj (use_tau false) / egj.
  // Returns (dq, base_rate, cond, residual (m,) of all rows, M_bb positive definite).
  py::tuple exact(const py::handle& h_, const py::handle& R_B_, const py::handle& v_task_,
                  const py::handle& k_target_, bool use_tau) {
    View hv = view(h_, 6, 1, "h");
    View R_B = view(R_B_, 3, 3, "R_B");
    View vt = view(v_task_, n_ee, 1, "v_task");
    View kt = view(k_target_, 3, 1, "k_arm_target");
    Vec v = vt.m();
    const bool pd = build_core(hv.p, hv.rs, R_B.m());
    const double cond = exact_core(v, Vec3(kt(0), kt(1), kt(2)), use_tau);
    return py::make_tuple(new_vec(dq), new_vec(base), cond, new_vec(res), pd);
  }

  // After build_core: the rhs, the min-norm dq, the residuals (res) and the base rate
  // (base) of gj (use_tau false) / egj; returns cond_2 (NaN: rows not finite).
  double exact_core(const Vec& v_task, const Vec3& k_target, bool use_tau) {
    auto p = P.m();
    auto c = p.col(n);
    rhs.head(n_ee) = v_task - c.head(n_ee);  // Eq. 26
    if (n_tau) rhs.tail(n_tau) = R_sel.m() * k_target - c.tail(n_tau);  // Eq. 34 corrected
    const Index ms = use_tau ? m : n_ee;
    if (ms > n) throw std::invalid_argument("Rows.exact: more rows than arm DOF");
    A_all = A.m();
    dq.setZero();
    double cond = std::numeric_limits<double>::quiet_NaN();
    if (A_all.topRows(ms).allFinite() && rhs.head(ms).allFinite()) {
      Mat& At = use_tau ? At_all : At_ee;
      Eigen::HouseholderQR<Mat>& qr = use_tau ? qr_all : qr_ee;
      auto& sv = use_tau ? sv_all : sv_ee;
      At = A_all.topRows(ms).transpose();
      qr.compute(At);
      Rt = qr.matrixQR().topRows(ms).triangularView<Eigen::Upper>();
      sv.compute(Rt, 0);
      const Vec& s = sv.singularValues();
      const double s0 = s[0], sm = s[s.size() - 1];
      cond = sm > 0 ? s0 / sm : std::numeric_limits<double>::infinity();
      if (std::isfinite(cond)) {  // A x = R^T Q^T x = b, x in range(Q): the min-norm x (Eq. 8)
        ypad.setZero();
        ypad.head(ms) = Rt.transpose().triangularView<Eigen::Lower>().solve(rhs.head(ms));
        dq.noalias() = qr.householderQ() * ypad;
      }
    }
    res.noalias() = A_all * dq;
    res -= rhs;
    auto w = W.m();
    base = w.col(n);
    base.noalias() -= w.leftCols(n) * dq;  // v_b = v_free - X dq (Eqs. 23-24)
    return cond;
  }
};

// MomentumModel.rates_into (uamqp/core/momentum_model.py) with SpatialHover's PID.
struct Rates {
  std::shared_ptr<State> st;
  double m_T, g, z_ref, ff_N, kpz, kdz, kiz;
  Mat3 R_ref;
  Vec3 kp, kd, ki, trim;

  Rates(std::shared_ptr<State> s, double m_T_, double g_, double z_ref_, const py::handle& R_ref_, double ff_N_, double kpz_,
        double kdz_, double kiz_, const py::handle& kp_, const py::handle& kd_, const py::handle& ki_,
        const py::handle& trim_)
      : st(std::move(s)), m_T(m_T_), g(g_), z_ref(z_ref_), ff_N(ff_N_), kpz(kpz_), kdz(kdz_), kiz(kiz_) {
    R_ref = view(R_ref_, 3, 3, "R_ref").m();
    kp = vec3(kp_, "kp"), kd = vec3(kd_, "kd"), ki = vec3(ki_, "ki"), trim = vec3(trim_, "trim");
  }

  // out (23,): DH, DINTEG, K_RATE, K_ARM, TAU, F_LOAD, THRUST (momentum_model.py's layout).
  void rates(const py::handle& v_, const py::handle& h_, const py::handle& integ_,
             const py::object& F_, const py::handle& R_B_, const py::handle& r_B_,
             const py::handle& ee_, const py::handle& out_) {
    View R_B = view(R_B_, 3, 3, "R_B"), r_B = view(r_B_, 3, 1, "r_B"), ee = view(ee_, 3, 1, "ee");
    const Index nv = st->nv;
    View v = view(v_, nv, 1, "v"), hv = view(h_, 6, 1, "h"), ig = view(integ_, 4, 1, "integ");
    View out = view(out_, 23, 1, "out");
    Vec3 F = Vec3::Zero();
    if (!F_.is_none()) F = vec3(F_, "F_load");
    double h[6], g4[4], o[23];
    for (int i = 0; i < 6; ++i) h[i] = hv(i);
    for (int i = 0; i < 4; ++i) g4[i] = ig(i);
    rates_core(Vec(v.m()), h, g4, F, R_B.m(), Vec3(r_B(0), r_B(1), r_B(2)),
               Vec3(ee(0), ee(1), ee(2)), o);
    for (int i = 0; i < 23; ++i) out(i) = o[i];
  }

  void rates_core(const Vec& v, const double* hv, const double* ig, const Vec3& F,
                  const Mat3& R, const Vec3& rB, const Vec3& ee, double* o) const {
    Eigen::Matrix<double, 6, 1> tw = st->J_B.m() * v;  // (v_B, omega) at B, world
    Vec3 vB = tw.head<3>(), om = tw.tail<3>();
    const double z_B = rB[2];
    const double U1 = ff_N - kpz * (z_B - z_ref) - kdz * vB[2] - kiz * ig[0];
    Vec3 e_R = log3(R_ref.transpose() * R);
    Vec3 w_body = R.transpose() * om;
    Vec3 iR(ig[1], ig[2], ig[3]);
    Vec3 tau = trim - kp.cwiseProduct(e_R) - kd.cwiseProduct(w_body) - ki.cwiseProduct(iR);
    Vec3 mom = Vec3::Zero();
    if (F[0] != 0.0 || F[1] != 0.0 || F[2] != 0.0) mom = (ee - rB).cross(F);
    Vec3 L(hv[0], hv[1], hv[2]);
    Vec3 cg(st->grav(6), st->grav(7), st->grav(8)), ag(st->grav(3), st->grav(4), st->grav(5));
    Vec3 dL = U1 * R.col(2) + F;  // Eq. 27
    dL[2] -= m_T * g;
    Vec3 dK = R * tau + cg + mom - vB.cross(L);  // Eq. 28 (moving pole B)
    Eigen::Matrix<double, 6, 1> arm = st->H_arm.m() * v;
    Vec3 kr = ag + mom - vB.cross(arm.head<3>());  // Eq. 31
    for (int i = 0; i < 3; ++i) {
      o[i] = dL[i], o[3 + i] = dK[i], o[7 + i] = e_R[i], o[10 + i] = kr[i];
      o[13 + i] = arm[3 + i], o[16 + i] = tau[i], o[19 + i] = F[i];
    }
    o[6] = z_B - z_ref;
    o[22] = U1;
  }
};

// q (+) v dt of a free-flyer root with additive joints: p+ = p + R v_lin dt, quat+ = quat
// exp3(w dt) (first-order renormalised, as Pinocchio's SO3 integrate), joints q + v dt.
// out (nq,) may alias q.
void integrate_ff_core(const double* q, Index nq, const double* v, double dt, const Mat3& R,
                       double* o) {
  Eigen::Quaterniond q0(q[6], q[3], q[4], q[5]);
  Vec3 p = Vec3(q[0], q[1], q[2]) + R * Vec3(v[0], v[1], v[2]) * dt;
  Vec3 w = Vec3(v[3], v[4], v[5]) * dt;
  const double th2 = w.squaredNorm(), th = std::sqrt(th2);
  double c, s;  // exp3 as a quaternion: (cos(th/2), sin(th/2)/th w)
  if (th < 1e-4) {
    c = 1.0 - th2 / 8.0 + th2 * th2 / 384.0;
    s = 0.5 - th2 / 48.0 + th2 * th2 / 3840.0;
  } else {
    c = std::cos(0.5 * th), s = std::sin(0.5 * th) / th;
  }
  Eigen::Quaterniond dq(c, s * w[0], s * w[1], s * w[2]);
  Eigen::Quaterniond r = q0 * dq;
  const double n2 = r.squaredNorm();
  r.coeffs() *= (3.0 - n2) / 2.0;  // first-order normalisation
  for (int i = 0; i < 3; ++i) o[i] = p[i];
  o[3] = r.x(), o[4] = r.y(), o[5] = r.z(), o[6] = r.w();
  for (Index i = 7; i < nq; ++i) o[i] = q[i] + v[i - 1] * dt;
}

py::array_t<double> integrate_free_flyer(const py::handle& q_, const py::handle& v_, double dt,
                                         const py::object& R_) {
  if (!py::isinstance<py::array>(q_)) throw std::invalid_argument("q: not a numpy array");
  const Index nq = py::reinterpret_borrow<py::array>(q_).shape(0), nv = nq - 1;
  View q = view(q_, nq, 1, "q"), v = view(v_, nv, 1, "v");
  Vec qc(nq), vc(nv);
  for (Index i = 0; i < nq; ++i) qc[i] = q(i);
  for (Index i = 0; i < nv; ++i) vc[i] = v(i);
  Eigen::Quaterniond q0(qc[6], qc[3], qc[4], qc[5]);
  Mat3 R = R_.is_none() ? q0.toRotationMatrix() : Mat3(view(R_, 3, 3, "R_root").m());
  py::array_t<double> out_a(nq);
  integrate_ff_core(qc.data(), nq, vc.data(), dt, R, out_a.mutable_data());
  return out_a;
}


// ---- The QP step's glue (uamqp/qp/viability.py, uamqp/qp/formulation.py) ----------------
constexpr double INF = std::numeric_limits<double>::infinity();

// n floats from a Python list (the per-step path's type) or a float64 1-D array.
void read_seq(const py::handle& obj, Index n, double* out, const char* name) {
  PyObject* o = obj.ptr();
  if (PyList_Check(o)) {
    if (PyList_GET_SIZE(o) != n)
      throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(n) + " values");
    for (Index i = 0; i < n; ++i) {
      const double v = PyFloat_AsDouble(PyList_GET_ITEM(o, i));
      if (v == -1.0 && PyErr_Occurred()) throw py::error_already_set();
      out[i] = v;
    }
    return;
  }
  View v = view(obj, n, 1, name);
  for (Index i = 0; i < n; ++i) out[i] = v(i);
}

// braking_rate (viability.py): the largest rate that brakes at u per step within gain d.
double braking_rate(double d, double u, double dt, double gain) {
  const double gd = gain * d;
  if (!(gd > 0.0)) return 0.0;
  if (std::isinf(gd)) return INF;
  if (std::isinf(u)) return gd / dt;
  double m = std::floor((std::sqrt(1.0 + 8.0 * gd / (u * dt)) - 1.0) / 2.0);
  while (m > 0 && dt * u * m * (m + 1.0) / 2.0 > gd) m -= 1.0;  // the same IEEE operations
  while (dt * u * (m + 1.0) * (m + 2.0) / 2.0 <= gd) m += 1.0;
  return gd / ((m + 1.0) * dt) + u * m / 2.0;
}

// ViabilityBounds.box / step_violation (viability.py), the viable path: box() returns false
// at the first joint that is not viable (the caller re-runs the reference for the recovery
// box and the reason); lower/upper are then partly written.
struct Viability {
  Index n;
  double dt, gain, u, round_tol;
  std::vector<double> lo, hi, vm, far, qmin, qmax, qa, pa, da;

  Viability(double dt_, double gain_, double u_, double round_tol_, std::vector<double> lo_,
            std::vector<double> hi_, std::vector<double> vm_, std::vector<double> far_,
            std::vector<double> qmin_, std::vector<double> qmax_)
      : n((Index)lo_.size()), dt(dt_), gain(gain_), u(u_), round_tol(round_tol_),
        lo(std::move(lo_)), hi(std::move(hi_)), vm(std::move(vm_)), far(std::move(far_)),
        qmin(std::move(qmin_)), qmax(std::move(qmax_)), qa(n), pa(n), da(n) {
    for (auto* v : {&hi, &vm, &far, &qmin, &qmax})
      if ((Index)v->size() != n) throw std::invalid_argument("Viability: one value per joint");
  }

  bool box(const py::handle& q_, const py::handle& p_, const py::handle& lower_,
           const py::handle& upper_) {
    read_seq(q_, n, qa.data(), "q");
    read_seq(p_, n, pa.data(), "dq_prev");
    View L = view(lower_, n, 1, "lower"), U = view(upper_, n, 1, "upper");
    return box_core(qa.data(), pa.data(), L, U);
  }

  bool box_core(const double* qv, const double* pv, const View& L, const View& U) const {
    for (Index j = 0; j < n; ++j) {
      const double qj = qv[j], pj = pv[j], v = vm[j];
      double d = hi[j] - qj;
      const double hi_b = d >= far[j] ? INF : braking_rate(d, u, dt, gain);
      d = qj - lo[j];
      const double lo_b = d >= far[j] ? -INF : -braking_rate(d, u, dt, gain);
      double lj = -v, a = pj - u;  // max/min as Python's builtins compare
      if (a > lj) lj = a;
      if (lo_b > lj) lj = lo_b;
      double hj = v;
      a = pj + u;
      if (a < hj) hj = a;
      if (hi_b < hj) hj = hi_b;
      if (!(lo[j] - round_tol <= qj && qj <= hi[j] + round_tol)) return false;
      if (lj > hj) {
        if (!(lj - hj <= round_tol)) return false;
        double c = 0.5 * (lj + hj);
        if (-v > c) c = -v;
        if (v < c) c = v;
        lj = hj = c;
      }
      L(j) = lj;
      U(j) = hj;
    }
    return true;
  }

  double step_violation(const py::handle& q_, const py::handle& dq_, const py::handle& p_) {
    read_seq(q_, n, qa.data(), "q");
    read_seq(dq_, n, da.data(), "dq");
    read_seq(p_, n, pa.data(), "dq_prev");
    return step_violation_core(qa.data(), da.data(), pa.data());
  }

  // step_violation on the arm coordinates q, the step's rates dq and the previous rates p.
  double step_violation_core(const double* q, const double* dq, const double* p) const {
    double v = 0.0;
    for (Index j = 0; j < n; ++j) {
      const double d = dq[j], qn = q[j] + d * dt;
      double a = qn - qmax[j];
      if (a > v) v = a;
      a = qmin[j] - qn;
      if (a > v) v = a;
      a = std::fabs(d) - vm[j];
      if (a > v) v = a;
      a = std::fabs(d - p[j]) - u;
      if (a > v) v = a;
    }
    return v;
  }
};

// Whether obj is a writeable float64 numpy array of shape (size,) (view() would accept it).
bool is_f64_vector(const py::handle& obj, Index size) {
  PyObject* o = obj.ptr();
  if (!py::detail::npy_api::get().PyArray_Check_(o)) return false;
  auto* ap = py::detail::array_proxy(o);
  auto* d = py::detail::array_descriptor_proxy(ap->descr);
  return ap->nd == 1 && ap->dimensions[0] == size && d->type_num == py::detail::npy_api::NPY_DOUBLE_ &&
         d->byteorder != '>' && (ap->flags & py::detail::npy_api::NPY_ARRAY_WRITEABLE_);
}

bool all_finite(const View& v) {
  for (Index i = 0; i < v.r; ++i)
    for (Index j = 0; j < v.c; ++j)
      if (!std::isfinite(v(i, j))) return false;
  return true;
}

bool any_nan(const View& v) {
  for (Index i = 0; i < v.r; ++i)
    if (std::isnan(v(i))) return true;
  return false;
}

// StepQp's per-step tests (formulation.py): the KKT shortcut (_equality_optimum), the check
// of a backend's answer (_check), the status residuals (_status) and the polish on an active
// set (_polish, _polish_dq, _certify; pinned by tests/test_kernel_polish.py). Every function returns
// None where the reference must decide (non-finite inputs, a rejected answer whose reason
// the reference words); rows are in the caller's order.
struct StepQpKernel {
  Index n, m;
  std::vector<Index> eq, soft, bnd, order;
  std::vector<int> kind;  // 0 soft, 1 track, 2 torque, 3 actuator (_status)
  Vec w, l1_eq, q2, beta_b, beta;
  double box_tol, row_tol, status_tol;
  bool bnd_any;
  std::vector<char> is_bnd;
  Mat Ae, As, P, Y, K;
  Vec x0, g, lam, rhs, xv;
  Eigen::LLT<Mat> llt_P, llt_K;

  StepQpKernel(Index n_, std::vector<Index> eq_, std::vector<Index> soft_, std::vector<Index> bnd_,
               std::vector<Index> order_, std::vector<int> kind_, std::vector<double> w_,
               std::vector<double> l1_eq_, std::vector<double> q2_, std::vector<double> beta_,
               double box_tol_, double row_tol_, double status_tol_)
      : n(n_), m((Index)order_.size()), eq(std::move(eq_)), soft(std::move(soft_)),
        bnd(std::move(bnd_)), order(std::move(order_)), kind(std::move(kind_)),
        box_tol(box_tol_), row_tol(row_tol_), status_tol(status_tol_) {
    auto vec = [](const std::vector<double>& v) { return Eigen::Map<const Vec>(v.data(), (Index)v.size()); };
    w = vec(w_), l1_eq = vec(l1_eq_), q2 = vec(q2_), beta = vec(beta_);
    if (w.size() != n || beta.size() != m || (Index)kind.size() != m ||
        l1_eq.size() != (Index)eq.size() || q2.size() != (Index)soft.size())
      throw std::invalid_argument("StepQpKernel: inconsistent sizes");
    for (auto* s : {&eq, &soft, &bnd, &order})
      for (Index i : *s)
        if (i < 0 || i >= m) throw std::invalid_argument("StepQpKernel: a row index outside 0..m-1");
    beta_b.resize((Index)bnd.size());
    is_bnd.assign(m, 0);
    for (size_t k = 0; k < bnd.size(); ++k) beta_b[k] = beta[bnd[k]], is_bnd[bnd[k]] = 1;
    bnd_any = !bnd.empty();
    const Index me = (Index)eq.size(), ns = (Index)soft.size();
    Ae.resize(me, n), As.resize(ns, n), P.resize(n, n), Y.resize(n, me), K.resize(me, me);
    x0.resize(n), g.resize(n), lam.resize(me), rhs.resize(me), xv.resize(n);
    llt_P = Eigen::LLT<Mat>(n);
    llt_K = Eigen::LLT<Mat>(me);
  }

  // _equality_optimum: (x, A x - r) if accepted, False if rejected, None: the reference.
  py::object shortcut(const py::handle& A_, const py::handle& r_, const py::handle& lower_,
                      const py::handle& upper_, const py::handle& c_, const py::object& G_,
                      const py::object& h_) {
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r"), lo = view(lower_, n, 1, "lower");
    View up = view(upper_, n, 1, "upper"), c = view(c_, n, 1, "c_dq");
    const int got = shortcut_core(A, r, lo, up, c, G_, h_);
    if (got == REFERENCE) return py::none();
    if (got == REJECTED) return py::bool_(false);
    py::array_t<double> x_out(n), res_out(m);
    double* xo = x_out.mutable_data();
    double* ro = res_out.mutable_data();
    for (Index j = 0; j < n; ++j) xo[j] = xv[j];
    for (Index i = 0; i < m; ++i) ro[i] = A.m().row(i).dot(xv) - r(i);
    return py::make_tuple(x_out, res_out);
  }

  enum { ACCEPTED = 0, REJECTED = 1, REFERENCE = 2 };

  // The decision of ``shortcut`` (x in xv when ACCEPTED); REFERENCE: non-finite inputs.
  int shortcut_core(const View& A, const View& r, const View& lo, const View& up, const View& c,
                    const py::object& G_, const py::object& h_) {
    if (!all_finite(A) || !all_finite(r) || !all_finite(c) || any_nan(lo) || any_nan(up))
      return REFERENCE;
    const Index me = (Index)eq.size(), ns = (Index)soft.size();
    for (Index k = 0; k < me; ++k) Ae.row(k) = A.m().row(eq[k]);
    if (ns) {
      for (Index k = 0; k < ns; ++k) As.row(k) = A.m().row(soft[k]);
      P.setZero();
      P.diagonal() = w;
      P.noalias() += As.transpose() * q2.asDiagonal() * As;
      g = c.m();
      for (Index k = 0; k < ns; ++k) g.noalias() -= As.row(k).transpose() * (q2[k] * r(soft[k]));
      llt_P.compute(P);
      if (llt_P.info() != Eigen::Success) return REJECTED;
      x0 = llt_P.solve(-g);
      if (me) Y = llt_P.solve(Ae.transpose());
    } else {
      x0 = -c.m().col(0).cwiseQuotient(w);
      Y = Ae.transpose();
      for (Index j = 0; j < n; ++j) Y.row(j) /= w[j];
    }
    if (me) {
      if (me > n) return REJECTED;
      K.noalias() = Ae * Y;
      for (Index k = 0; k < me; ++k) rhs[k] = r(eq[k]);
      rhs.noalias() -= Ae * x0;
      llt_K.compute(K);
      if (llt_K.info() != Eigen::Success) return REJECTED;
      lam = llt_K.solve(rhs);
      for (Index k = 0; k < me; ++k)
        if (!(std::fabs(lam[k]) < l1_eq[k])) return REJECTED;  // also NaN
      xv = x0;
      xv.noalias() += Y * lam;
    } else {
      xv = x0;
    }
    for (Index j = 0; j < n; ++j)
      if (!(lo(j) <= xv[j] && xv[j] <= up(j))) return REJECTED;
    for (size_t k = 0; k < bnd.size(); ++k)
      if (std::fabs(A.m().row(bnd[k]).dot(xv) - r(bnd[k])) > beta_b[k]) return REJECTED;
    if (!G_.is_none()) {
      if (!py::isinstance<py::array>(G_)) return REFERENCE;
      const Index k = py::reinterpret_borrow<py::array>(G_).shape(0);
      View G = view(G_, k, n, "G"), h = view(h_, k, 1, "h");
      for (Index i = 0; i < k; ++i)
        if (G.m().row(i).dot(xv) > h(i)) return REJECTED;
    }
    return ACCEPTED;
  }

  // _check: (dq on the box, A dq - r) if the answer x = [dq; s+; s-] (solver order) passes,
  // None otherwise (the reference then says why) or on non-finite inputs.
  py::object check(const py::handle& x_, const py::handle& A_, const py::handle& r_,
                   const py::handle& lower_, const py::handle& upper_, const py::object& G_,
                   const py::object& h_) {
    if (!is_f64_vector(x_, n + 2 * m)) return py::none();
    View x = view(x_, n + 2 * m, 1, "x"), A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    View lo = view(lower_, n, 1, "lower"), up = view(upper_, n, 1, "upper");
    if (!all_finite(x) || !all_finite(A) || !all_finite(r) || any_nan(lo) || any_nan(up))
      return py::none();
    View G, h;
    const View* Gp = nullptr;
    if (!G_.is_none()) {
      if (!py::isinstance<py::array>(G_)) return py::none();
      const Index k = py::reinterpret_borrow<py::array>(G_).shape(0);
      G = view(G_, k, n, "G"), h = view(h_, k, 1, "h");
      if (!all_finite(G) || any_nan(h)) return py::none();
      Gp = &G;
    }
    py::array_t<double> dq_out(n), res_out(m);
    if (!check_core(x, A, r, lo, up, Gp, &h, dq_out.mutable_data(), res_out.mutable_data()))
      return py::none();
    return py::make_tuple(dq_out, res_out);
  }

  // The decision of ``check`` on finite inputs (G: none or its rows, with h): true, dq (n) and
  // res (m) written, if the answer passes.
  bool check_core(const View& x, const View& A, const View& r, const View& lo, const View& up,
                  const View* G, const View* h, double* dq, double* res) const {
    double out = 0.0;
    for (Index j = 0; j < n; ++j) out = std::max({out, x(j) - up(j), lo(j) - x(j)});
    for (Index i = n; i < n + 2 * m; ++i) out = std::max(out, -x(i));
    if (out > box_tol) return false;
    for (Index j = 0; j < n; ++j) dq[j] = out > 0.0 ? std::min(std::max(x(j), lo(j)), up(j)) : x(j);
    Eigen::Map<const Vec> dqv(dq, n);
    if (G) {
      double worst = 0.0, hmax = 0.0;
      for (Index i = 0; i < G->r; ++i) {
        worst = std::max(worst, G->m().row(i).dot(dqv) - (*h)(i));
        if (std::isfinite((*h)(i))) hmax = std::max(hmax, std::fabs((*h)(i)));
      }
      if (worst / (1.0 + hmax) > row_tol) return false;
    }
    double worst = 0.0, rmax = 0.0;
    for (Index k = 0; k < m; ++k) {
      const Index i = order[k];  // solver row k is caller row i
      const double e = A.m().row(i).dot(dqv) - r(i), s = x(n + k) - x(n + m + k);
      res[i] = e;
      const double err = is_bnd[i] ? std::max(std::fabs(e) - beta[i] - std::fabs(s), 0.0)
                                   : std::fabs(e - s);
      worst = std::max(worst, err);
      rmax = std::max(rmax, std::fabs(r(i)));
    }
    return !(m && worst / (1.0 + rmax) > row_tol);
  }

  // set_step: the step's numbers into the packed QpProblem arrays (uamqp/qp/problem.py):
  // Ad (m_eq + m_in, N) = [A; C] in solver order, bu = [upper; b; u], bl = [lower; b; l]
  // (N = n + 2m unknowns), c (N,). ``g_rows`` rows of G written at the last step are
  // cleared; returns the number written now.
  Index set_step(const py::handle& A_, const py::handle& r_, const py::handle& lower_,
                 const py::handle& upper_, const py::object& c_, const py::object& G_,
                 const py::object& h_, const py::handle& Ad_, const py::handle& bu_,
                 const py::handle& bl_, const py::handle& cp_, Index me, Index g_rows) {
    const Index N = n + 2 * m;
    if (!py::isinstance<py::array>(Ad_)) throw std::invalid_argument("Ad: not a numpy array");
    const Index rows = py::reinterpret_borrow<py::array>(Ad_).shape(0), mi = rows - me;
    if (me < 0 || me > m || mi < m - me) throw std::invalid_argument("set_step: m_eq");
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r"), lo = view(lower_, n, 1, "lower");
    View up = view(upper_, n, 1, "upper"), Ad = view(Ad_, rows, N, "Ad");
    View bu = view(bu_, N + rows, 1, "bu"), bl = view(bl_, N + rows, 1, "bl");
    View cp = view(cp_, N, 1, "c"), c, G, h;
    if (!c_.is_none()) c = view(c_, n, 1, "c_dq");
    Index k_new = 0;
    if (!G_.is_none()) {
      if (!py::isinstance<py::array>(G_)) throw std::invalid_argument("G: not a numpy array");
      k_new = py::reinterpret_borrow<py::array>(G_).shape(0);
      if (m + k_new > rows) throw std::invalid_argument("set_step: more G rows than max_ineq");
      G = view(G_, k_new, n, "G"), h = view(h_, k_new, 1, "h");
    }
    set_step_core(A, r, lo, up, c_.is_none() ? nullptr : &c, G, h, k_new, Ad, bu, bl, cp, me,
                  g_rows);
    return k_new;
  }

  // The writes of ``set_step`` (c: none or the dq part of c; G, h: k_new rows; sizes checked).
  void set_step_core(const View& A, const View& r, const View& lo, const View& up, const View* c,
                     const View& G, const View& h, Index k_new, const View& Ad, const View& bu,
                     const View& bl, const View& cp, Index me, Index g_rows) const {
    const Index N = n + 2 * m;
    for (Index k = 0; k < m; ++k) {
      const Index i = order[k];
      for (Index j = 0; j < n; ++j) Ad(k, j) = A(i, j);
      const double ri = r(i);
      if (k < me) {
        bu(N + k) = ri, bl(N + k) = ri;  // b in both halves
      } else {
        bu(N + k) = ri + beta[i], bl(N + k) = ri - beta[i];
      }
    }
    if (k_new || g_rows) {
      for (Index i = 0; i < g_rows; ++i) {  // last step's rows, now unused
        for (Index j = 0; j < n; ++j) Ad(m + i, j) = 0.0;
        bu(N + m + i) = INF;
      }
      for (Index i = 0; i < k_new; ++i) {
        for (Index j = 0; j < n; ++j) Ad(m + i, j) = G(i, j);
        bu(N + m + i) = h(i);
      }
    }
    for (Index j = 0; j < n; ++j) bu(j) = up(j), bl(j) = lo(j);
    for (Index j = 0; j < n; ++j) cp(j) = c ? (*c)(j) : 0.0;
  }

  // ---- the polish (formulation.py StepQp._polish_dq and the functions it calls) ----------
  // Per-row numbers in the caller's order: l1 w_i, k2 = 2 (q_i + eps/2 w_i), soft flags.
  Vec l1_a, k2_a;
  std::vector<char> soft_a;
  double rcond_min = 0.0, g_norm_min = 0.0;
  bool polish_ready = false;
  std::vector<int> codes;
  std::vector<char> lo_fix, hi_fix, g_held;
  std::vector<Index> fix, held, gi;
  std::string key;
  Vec dq_p, sl_p, e_p, lin, wk, gv, xk, tv;
  Mat H, KK;
  Eigen::PartialPivLU<Mat> plu;

  void set_polish(std::vector<double> l1_, std::vector<double> k2_, std::vector<bool> soft_,
                  double rcond_min_, double g_norm_min_, double warm_tol_, int exchanges_) {
    if ((Index)l1_.size() != m || (Index)k2_.size() != m || (Index)soft_.size() != m)
      throw std::invalid_argument("StepQpKernel.set_polish: one value per row");
    l1_a = Eigen::Map<const Vec>(l1_.data(), m), k2_a = Eigen::Map<const Vec>(k2_.data(), m);
    soft_a.assign(soft_.begin(), soft_.end());
    rcond_min = rcond_min_, g_norm_min = g_norm_min_, warm_tol = warm_tol_;
    if (exchanges_ < 0) throw std::invalid_argument("StepQpKernel.set_polish: exchanges < 0");
    exchanges = exchanges_;
    codes.resize(m), lo_fix.resize(n), hi_fix.resize(n);
    dq_p.resize(n), sl_p.resize(m), e_p.resize(m), lin.resize(m), wk.resize(m), gv.resize(n);
    xk.resize(n), H.resize(n, n);
    polish_ready = true;
  }

  // _polish_dq on x = [dq; s+; s-] (solver order; _polish): sl and e = A dq - r computed here.
  py::object polish_x(const py::handle& x_, const py::handle& A_, const py::handle& r_,
                      const py::handle& lower_, const py::handle& upper_, const py::handle& c_,
                      double tol, const py::object& tried, const py::object& G_,
                      const py::object& h_) {
    if (!is_f64_vector(x_, n + 2 * m)) return py::none();
    View x = view(x_, n + 2 * m, 1, "x"), A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    if (!all_finite(x) || !all_finite(A) || !all_finite(r)) return py::none();
    for (Index j = 0; j < n; ++j) dq_p[j] = x(j);
    for (Index k = 0; k < m; ++k) sl_p[order[k]] = x(n + k) - x(n + m + k);
    for (Index i = 0; i < m; ++i) e_p[i] = A.m().row(i).dot(dq_p) - r(i);
    return polish_core(A, r, lower_, upper_, c_, tol, tried, G_, h_);
  }

  // _polish_dq(dq, sl, e, ...): dq (n,) array, sl (m,) list or array, e (m,) array.
  py::object polish_dq(const py::handle& dq_, const py::handle& sl_, const py::handle& e_,
                       const py::handle& A_, const py::handle& r_, const py::handle& lower_,
                       const py::handle& upper_, const py::handle& c_, double tol,
                       const py::object& tried, const py::object& G_, const py::object& h_) {
    if (!is_f64_vector(dq_, n) || !is_f64_vector(e_, m)) return py::none();
    read_seq(dq_, n, dq_p.data(), "dq");
    read_seq(sl_, m, sl_p.data(), "sl");
    read_seq(e_, m, e_p.data(), "e");
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    if (!dq_p.allFinite() || !sl_p.allFinite() || !e_p.allFinite() || !all_finite(A) ||
        !all_finite(r))
      return py::none();
    return polish_core(A, r, lower_, upper_, c_, tol, tried, G_, h_);
  }

  // The per-step arrays of the polish (box, c_dq, G rows), read once per call; false on
  // non-finite entries (the reference decides then).
  struct Step {
    View lo, up, c, G, h;
    Index kg = 0;
    bool has_g = false;
  };
  bool load(Step& st, const py::handle& lower_, const py::handle& upper_, const py::handle& c_,
            const py::object& G_, const py::object& h_) {
    if (!polish_ready) throw std::runtime_error("StepQpKernel: set_polish was not called");
    st.lo = view(lower_, n, 1, "lower"), st.up = view(upper_, n, 1, "upper");
    st.c = view(c_, n, 1, "c_dq");
    if (any_nan(st.lo) || any_nan(st.up) || !all_finite(st.c)) return false;
    st.has_g = !G_.is_none();
    if (st.has_g) {
      if (!py::isinstance<py::array>(G_)) return false;
      st.kg = py::reinterpret_borrow<py::array>(G_).shape(0);
      st.G = view(G_, st.kg, n, "G"), st.h = view(h_, st.kg, 1, "h");
      if (!all_finite(st.G) || any_nan(st.h)) return false;
    }
    return true;
  }

  // The decision of _polish_dq from dq_p, sl_p, e_p: the polished x (n,) array, False if it is
  // not a KKT point (or its active set is in ``tried``), None: the reference decides
  // (non-finite inputs; nothing is added to ``tried`` then).
  py::object polish_core(const View& A, const View& r, const py::handle& lower_,
                         const py::handle& upper_, const py::handle& c_, double tol,
                         const py::object& tried, const py::object& G_, const py::object& h_) {
    Step st;
    if (!load(st, lower_, upper_, c_, G_, h_) || !std::isfinite(tol)) return py::none();
    active_set(st.lo, st.up, tol, st.has_g, st.G, st.h, st.kg);
    if (!tried.is_none()) {  // the same active set is not solved twice (_active_set)
      if (!PySet_Check(tried.ptr())) throw std::invalid_argument("tried: not a set");
      py::bytes k(key);
      const int in = PySet_Contains(tried.ptr(), k.ptr());
      if (in < 0) throw py::error_already_set();
      if (in) return py::bool_(false);
      if (PySet_Add(tried.ptr(), k.ptr()) < 0) throw py::error_already_set();
    }
    if (!kkt_point(A, r, st.lo, st.up, st.c, st.G, st.h, st.kg)) return py::bool_(false);
    return new_vec(xk);
  }

  // _certify: the one QP's optimum on the active set of the levels' answer dq (n,) read at
  // each of ``tols`` (an active set already tried is not solved again), False if none is a
  // KKT point or dq breaks G dq <= h (relative ROW_TOL), None: the reference decides.
  py::object certify(const py::handle& dq_, const py::handle& A_, const py::handle& r_,
                     const py::handle& lower_, const py::handle& upper_, const py::handle& c_,
                     const std::vector<double>& tols, const py::object& G_, const py::object& h_) {
    if (!is_f64_vector(dq_, n)) return py::none();
    read_seq(dq_, n, dq_p.data(), "dq");
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    Step st;
    if (!dq_p.allFinite() || !all_finite(A) || !all_finite(r) ||
        !load(st, lower_, upper_, c_, G_, h_))
      return py::none();
    for (double t : tols)
      if (!std::isfinite(t)) return py::none();
    if (st.kg && g_violation(st.G, st.h, st.kg, dq_p) > row_tol) return py::bool_(false);
    residuals_of_dq(A, r);
    std::vector<std::string> seen;
    for (double tol : tols) {
      active_set(st.lo, st.up, tol, st.has_g, st.G, st.h, st.kg);
      if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
      seen.push_back(key);
      if (kkt_point(A, r, st.lo, st.up, st.c, st.G, st.h, st.kg)) return new_vec(xk);
    }
    return py::bool_(false);
  }

  // ---- the warm set (formulation.py StepQp._warm, _remember, commit) ---------------------
  // The active set of the last committed answer (warm_*) and of the last answer (pend_*),
  // read at warm_tol; state NONE (nothing to try), EMPTY (the shortcut's set: the shortcut
  // tried it already) or SET. A step taken makes the pending set the warm one (commit_set).
  enum { NONE = 0, EMPTY = 1, SET = 2 };
  double warm_tol = 0.0;
  int exchanges = 0;  // WARM_EXCHANGES: primal-dual exchanges past the warm set's first solve
  int warm_state = NONE, pend_state = NONE;
  std::vector<int> warm_codes, pend_codes;
  std::vector<char> warm_lo, warm_hi, warm_g, pend_lo, pend_hi, pend_g;

  // _remember(dq): the active set of the answer dq on the step's numbers, pending; a
  // non-finite answer leaves none.
  void remember_core(const Vec& dq, const View& A, const View& r, const View& lo, const View& up,
                     const View& G, const View& h, Index kg) {
    pend_state = NONE;
    if (!polish_ready || !dq.allFinite()) return;
    dq_p = dq;
    residuals_of_dq(A, r);
    active_set(lo, up, warm_tol, kg > 0, G, h, kg);
    bool empty = true;  // _is_empty: no joint fixed, no G row held, no row relaxed or at an edge
    for (Index j = 0; j < n && empty; ++j) empty = !lo_fix[j] && !hi_fix[j];
    for (Index i = 0; i < kg && empty; ++i) empty = !g_held[i];
    for (Index i = 0; i < m && empty; ++i)
      empty = codes[i] <= 1 || (codes[i] == 2 && beta[i] == 0.0);
    pend_codes = codes, pend_lo = lo_fix, pend_hi = hi_fix, pend_g = g_held;
    pend_state = empty ? EMPTY : SET;
  }

  // remember(dq | None, A, r, lower, upper, G, h): dq None is the shortcut's answer.
  void remember(const py::object& dq_, const py::handle& A_, const py::handle& r_,
                const py::handle& lower_, const py::handle& upper_, const py::object& G_,
                const py::object& h_) {
    if (dq_.is_none()) {
      pend_state = EMPTY;
      return;
    }
    pend_state = NONE;
    if (!is_f64_vector(dq_, n)) return;
    Vec dq(n);
    read_seq(dq_, n, dq.data(), "dq");
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    View lo = view(lower_, n, 1, "lower"), up = view(upper_, n, 1, "upper"), G, h;
    if (!all_finite(A) || !all_finite(r) || any_nan(lo) || any_nan(up)) return;
    Index kg = 0;
    if (!G_.is_none()) {
      if (!py::isinstance<py::array>(G_)) return;
      kg = py::reinterpret_borrow<py::array>(G_).shape(0);
      G = view(G_, kg, n, "G"), h = view(h_, kg, 1, "h");
      if (!all_finite(G) || any_nan(h)) return;
    }
    remember_core(dq, A, r, lo, up, G, h, kg);
  }

  void commit_set() {
    warm_state = pend_state;
    if (pend_state == SET)
      warm_codes = pend_codes, warm_lo = pend_lo, warm_hi = pend_hi, warm_g = pend_g;
  }

  void reset_set() { warm_state = pend_state = NONE; }
  // the warm set's held G rows (of the step it was taken on), or None if it holds no set
  py::object warm_g_held() const {
    if (warm_state != SET) return py::none();
    py::list out;
    for (char v : warm_g) out.append(py::bool_(v != 0));
    return out;
  }
  void forget() { pend_state = NONE; }  // a failed step: no set pending

  // _warm's decision on finite inputs: ACCEPTED (x in xk) if the warm set gives a KKT point
  // of this step's QP, REJECTED if not or there is no set to try (none, the shortcut's, or
  // one that held a G row of a step with another number of G rows: rows of another step
  // with none held are tried as none held).
  int warm_core(const View& A, const View& r, const View& lo, const View& up, const View& c,
                const View& G, const View& h, Index kg, const std::vector<char>* g_try = nullptr) {
    if (warm_state == NONE || (warm_state == EMPTY && exchanges == 0)) return REJECTED;
    if (warm_state == EMPTY) {  // the shortcut's set (it declined): its point seeds the exchanges
      for (Index i = 0; i < m; ++i) codes[i] = soft_a[i] ? 0 : beta[i] > 0.0 ? 1 : 2;
      std::fill(lo_fix.begin(), lo_fix.end(), 0), std::fill(hi_fix.begin(), hi_fix.end(), 0);
      g_held.assign(kg, 0);
    } else {
      if (g_try && (Index)g_try->size() == kg) {  // the held rows carried by key (_g_try)
        g_held = *g_try;
      } else if ((Index)warm_g.size() != kg) {  // none held (the exchanges add them)
        if (exchanges == 0)
          for (char v : warm_g)
            if (v) return REJECTED;
        g_held.assign(kg, 0);
      } else {
        g_held = warm_g;
      }
      codes = warm_codes, lo_fix = warm_lo, hi_fix = warm_hi;
    }
    for (int t = 0;; ++t) {
      if (!kkt_system(A, r, lo, up, c, G, h, kg)) return REJECTED;
      if (kkt_test(A, r, lo, up, G, h, kg)) return ACCEPTED;
      if (t == exchanges || !exchange(A, r, lo, up, G, h, kg)) return REJECTED;
    }
  }

  // _exchange: the set that the point of the last kkt_system (not a KKT point) points to, in
  // codes / lo_fix / hi_fix / g_held; false if it is the same set.
  bool exchange(const View& A, const View& r, const View& lo, const View& up, const View& G,
                const View& h, Index kg) {
    const Index nh = (Index)held.size(), ng = (Index)gi.size();
    was_codes = codes, was_lo = lo_fix, was_hi = hi_fix, was_held = g_held;  // members: no
    added.clear();                                                           // allocation
    Index k = 0;
    for (Index i = 0; i < m; ++i) {  // _exchange_rows
      const int c = codes[i];
      const double b = beta[i], v = A.m().row(i).dot(xk) - r(i);
      if (c == 2 || c == 3) {
        const double lm = sol_k[n + k++];
        if (c == 2 && lm > l1_a[i]) codes[i] = 4;
        else if ((c == 3 || b == 0.0) && lm < -l1_a[i]) codes[i] = 5;
        else if (b > 0.0 && (c == 2 ? lm < 0.0 : lm > 0.0)) codes[i] = 1;
      } else if (c == 1 && std::fabs(v) > b) {
        codes[i] = v > 0.0 ? 3 : 2;
      } else if ((c == 4 && -v < b) || (c == 5 && v < b)) {
        codes[i] = (c == 5 && b > 0.0) ? 3 : 2;
      }
    }
    const Index o = nh + ng;
    for (size_t kk = 0; kk < fix.size(); ++kk) {  // _exchange_joints: the fixed ones
      const Index j = fix[kk];
      const double nu = sol_k[n + o + (Index)kk];
      if (was_lo[j] && !was_hi[j] && nu < -scale_k) lo_fix[j] = 0;
      else if (was_hi[j] && !was_lo[j] && nu > scale_k) hi_fix[j] = 0;
    }
    for (Index j = 0; j < n; ++j) {  // the free ones
      if (was_lo[j] || was_hi[j] || !(xk[j] < lo(j) || xk[j] > up(j))) continue;
      (xk[j] < lo(j) ? lo_fix : hi_fix)[j] = 1;
      added.emplace_back(std::max(lo(j) - xk[j], xk[j] - up(j)), j);
    }
    if (kg) {  // _exchange_g
      for (Index kk = 0; kk < ng; ++kk)
        if (sol_k[n + nh + kk] > 0.0) g_held[gi[kk]] = 0;
      const double scale = g_scale(h, kg), nmax = g_norm_max(G, kg);
      for (Index i = 0; i < kg; ++i) {
        if (was_held[i] || !g_usable(G, i, nmax)) continue;
        const double d = (G.m().row(i).dot(xk) - h(i)) / scale;
        if (d > row_tol) g_held[i] = 1, added.emplace_back(d, -1 - i);
      }
    }
    fit();
    return codes != was_codes || lo_fix != was_lo || hi_fix != was_hi || g_held != was_held;
  }
  std::vector<int> was_codes;  // exchange's: the set before it and the hard constraints added
  std::vector<char> was_lo, was_hi, was_held;
  std::vector<std::pair<double, Index>> added;  // (violation, joint j or G row -1 - i)
  struct Cand { double l1, near; Index i; double lam; };
  std::vector<Cand> cand;

  // _fit: more held rows, held G rows and fixed joints than joints: relax the rows held
  // before the exchange (least L1 weight, then multiplier nearest its weight, first), then
  // keep only the most violated of the hard constraints just added, as many as fit.
  void fit() {
    Index na = 0;
    for (Index i = 0; i < m; ++i) na += codes[i] == 2 || codes[i] == 3;
    for (Index j = 0; j < n; ++j) na += lo_fix[j] || hi_fix[j];
    for (char v : g_held) na += v != 0;
    if (na <= n) return;
    cand.clear();
    for (size_t k = 0; k < held.size(); ++k) {  // the rows held before the exchange
      const Index i = held[k];
      const double lm = sol_k[n + (Index)k];
      if (codes[i] == 2 || codes[i] == 3) cand.push_back({l1_a[i], -std::fabs(lm) / l1_a[i], i, lm});
    }
    std::sort(cand.begin(), cand.end(), [](const Cand& a, const Cand& b) {
      return a.l1 != b.l1 ? a.l1 < b.l1 : a.near != b.near ? a.near < b.near : a.i < b.i;
    });
    for (size_t c = 0; c < cand.size() && na > n; ++c, --na) codes[cand[c].i] = cand[c].lam > 0.0 ? 4 : 5;
    std::sort(added.begin(), added.end());
    for (size_t c = 0; c < added.size() && (Index)c < na - n; ++c) {
      const Index j = added[c].second;
      if (j >= 0) lo_fix[j] = hi_fix[j] = 0;
      else g_held[-1 - j] = 0;
    }
  }

  // warm(A, r, lower, upper, c_dq, G, h, g_try): (x, A x - r) if accepted, False if not,
  // None: the reference decides (non-finite inputs). g_try: the held G rows carried by key.
  std::vector<char> g_try;
  py::object warm(const py::handle& A_, const py::handle& r_, const py::handle& lower_,
                  const py::handle& upper_, const py::handle& c_, const py::object& G_,
                  const py::object& h_, const py::object& g_try_) {
    View A = view(A_, m, n, "A"), r = view(r_, m, 1, "r");
    Step st;
    if (!all_finite(A) || !all_finite(r) || !load(st, lower_, upper_, c_, G_, h_))
      return py::none();
    g_try.clear();
    if (!g_try_.is_none())
      for (auto v : py::reinterpret_borrow<py::sequence>(g_try_)) g_try.push_back(v.cast<bool>());
    if (warm_core(A, r, st.lo, st.up, st.c, st.G, st.h, st.kg,
                  g_try_.is_none() ? nullptr : &g_try) != ACCEPTED)
      return py::bool_(false);
    py::array_t<double> res_out(m);
    double* ro = res_out.mutable_data();
    for (Index i = 0; i < m; ++i) ro[i] = A.m().row(i).dot(xk) - r(i);
    return py::make_tuple(new_vec(xk), res_out);
  }

  // e_p = A dq_p - r and the rows' slacks sl_p = sign(e) max(|e| - beta, 0) (_slacks).
  void residuals_of_dq(const View& A, const View& r) {
    for (Index i = 0; i < m; ++i) {
      const double e = A.m().row(i).dot(dq_p) - r(i);
      const double sg = e > 0.0 ? 1.0 : e < 0.0 ? -1.0 : 0.0;
      e_p[i] = e, sl_p[i] = sg * std::max(std::fabs(e) - beta[i], 0.0);
    }
  }

  // _g_violation: the largest (G x - h)_+ relative to 1 + max |h| (finite entries).
  static double g_violation(const View& G, const View& h, Index kg, const Vec& x) {
    double worst = 0.0;
    for (Index i = 0; i < kg; ++i) worst = std::max(worst, G.m().row(i).dot(x) - h(i));
    return worst / g_scale(h, kg);
  }

  // _g_excess's scale: 1 + max |h| over the finite entries.
  static double g_scale(const View& h, Index kg) {
    double hmax = 0.0;
    for (Index i = 0; i < kg; ++i)
      if (std::isfinite(h(i))) hmax = std::max(hmax, std::fabs(h(i)));
    return 1.0 + hmax;
  }

  // _g_usable: row i may be held (its norm above g_norm_min times nmax = g_norm_max).
  static double g_norm_max(const View& G, Index kg) {
    double nmax = 1.0;
    for (Index i = 0; i < kg; ++i) nmax = std::max(nmax, G.m().row(i).cwiseAbs().maxCoeff());
    return nmax;
  }
  bool g_usable(const View& G, Index i, double nmax) const {
    return G.m().row(i).cwiseAbs().maxCoeff() > g_norm_min * nmax;
  }

  // _active_set: the row codes (0 soft, 1 inactive bounded, 2 held (lower edge), 3 held at
  // a bounded row's upper edge, 4 relaxed below, 5 above), the fixed joints, the held G rows
  // and the key of the set (one byte per entry).
  void active_set(const View& lo, const View& up, double tl, bool has_g, const View& G,
                  const View& h, Index kg) {
    key.clear();
    for (Index i = 0; i < m; ++i) {
      const double v = e_p[i], s = sl_p[i], b = beta[i];
      int code;
      if (soft_a[i]) code = 0;
      else if (b > 0.0 && std::fabs(v) < b - tl) code = 1;
      else if (std::fabs(s) <= tl) code = (b > 0.0 && v > 0) ? 3 : 2;
      else code = s > 0 ? 5 : 4;
      codes[i] = code;
      key.push_back((char)('0' + code));
    }
    for (Index j = 0; j < n; ++j) {
      lo_fix[j] = dq_p[j] <= lo(j) + tl, hi_fix[j] = dq_p[j] >= up(j) - tl;
      key.push_back((char)('0' + lo_fix[j] + 2 * hi_fix[j]));
    }
    g_held.assign(kg, 0);
    if (!has_g) return;
    key.push_back('G');
    const double nmax = g_norm_max(G, kg);
    for (Index i = 0; i < kg; ++i) {
      g_held[i] = G.m().row(i).dot(dq_p) >= h(i) - tl && g_usable(G, i, nmax);
      key.push_back((char)('0' + g_held[i]));
    }
  }

  // _cost_terms, the KKT system and its LU (_kkt_solve), _multipliers_ok and _is_kkt: true
  // if xk is the KKT point of the full QP on the active set.
  bool kkt_point(const View& A, const View& r, const View& lo, const View& up, const View& c,
                 const View& G, const View& h, Index kg) {
    return kkt_system(A, r, lo, up, c, G, h, kg) && kkt_test(A, r, lo, up, G, h, kg);
  }

  // _set_point: the KKT system of the active set solved (xk; the multipliers in sol_k[n:],
  // the fixed joints' multiplier scale in scale_k); false if singular or too many rows.
  Vec sol_k;
  double scale_k = 0.0;
  bool kkt_system(const View& A, const View& r, const View& lo, const View& up, const View& c,
                  const View& G, const View& h, Index kg) {
    for (Index i = 0; i < m; ++i) {
      const int cd = codes[i];
      lin[i] = 0.0, wk[i] = 0.0;
      if (cd == 0) {
        lin[i] = -k2_a[i] * r(i), wk[i] = k2_a[i];
      } else if (cd >= 4) {
        const double s = cd == 5 ? 1.0 : -1.0;
        lin[i] = l1_a[i] * s - k2_a[i] * (r(i) + s * beta[i]), wk[i] = k2_a[i];
      }
    }
    H.noalias() = A.m().transpose() * wk.asDiagonal() * A.m();
    H.diagonal() += w;
    gv = c.m();
    gv.noalias() += A.m().transpose() * lin;
    fix.clear(), held.clear(), gi.clear();
    for (Index j = 0; j < n; ++j)
      if (lo_fix[j] || hi_fix[j]) fix.push_back(j);
    for (Index i = 0; i < m; ++i)
      if (codes[i] == 2 || codes[i] == 3) held.push_back(i);
    for (Index i = 0; i < kg; ++i)
      if (g_held[i]) gi.push_back(i);
    const Index nh = (Index)held.size(), ng = (Index)gi.size(), na = nh + ng + (Index)fix.size();
    if (na > n) return false;
    KK.setZero(n + na, n + na);
    tv.resize(n + na);
    KK.topLeftCorner(n, n) = H;
    tv.head(n) = -gv;
    for (Index k = 0; k < nh; ++k) {
      const Index i = held[k];
      KK.block(n + k, 0, 1, n) = A.m().row(i);
      tv[n + k] = r(i) + (codes[i] == 3 ? beta[i] : -beta[i]);
    }
    for (Index k = 0; k < ng; ++k) {
      KK.block(n + nh + k, 0, 1, n) = G.m().row(gi[k]);
      tv[n + nh + k] = h(gi[k]);
    }
    for (size_t k = 0; k < fix.size(); ++k) {
      const Index j = fix[k];
      KK(n + nh + ng + (Index)k, j) = 1.0;
      tv[n + nh + ng + (Index)k] = lo_fix[j] ? lo(j) : up(j);
    }
    KK.topRightCorner(n, na) = -KK.bottomLeftCorner(na, n).transpose();
    plu.compute(KK);
    const auto& U = plu.matrixLU();
    for (Index k = 0; k < n + na; ++k)  // dgetrf's info > 0: an exactly zero pivot
      if (U(k, k) == 0.0) return false;
    if (!(plu.rcond() > rcond_min)) return false;  // dgecon's estimate (docs/compiled-step.md)
    sol_k = plu.solve(tv);
    xk = sol_k.head(n);
    for (size_t k = 0; k < fix.size(); ++k) xk[fix[k]] = tv[n + nh + ng + (Index)k];
    scale_k = 1e-9 * (1.0 + gv.cwiseAbs().maxCoeff());
    return true;
  }

  // _point_is_kkt: the point of the last kkt_system is a KKT point of the full QP.
  bool kkt_test(const View& A, const View& r, const View& lo, const View& up, const View& G,
                const View& h, Index kg) const {
    const Index nh = (Index)held.size(), ng = (Index)gi.size();
    const Vec& sol = sol_k;
    const double scale = scale_k;
    for (Index k = 0; k < nh; ++k) {  // _multipliers_ok (NaN fails every comparison)
      const Index i = held[k];
      const double lam = sol[n + k];
      const double lo_l = (beta[i] > 0.0 && codes[i] != 3) ? 0.0 : -l1_a[i];
      const double hi_l = codes[i] == 3 ? 0.0 : l1_a[i];
      if (!(lam >= lo_l && lam <= hi_l)) return false;
    }
    for (Index k = 0; k < ng; ++k)
      if (!(sol[n + nh + k] <= 0.0)) return false;
    for (size_t k = 0; k < fix.size(); ++k) {
      const Index j = fix[k];
      const double v = sol[n + nh + ng + (Index)k];
      if (!(v >= (lo_fix[j] ? -scale : -INF) && v <= (hi_fix[j] ? scale : INF))) return false;
    }
    for (Index j = 0; j < n; ++j)  // _is_kkt
      if (!(std::isfinite(xk[j]) && xk[j] >= lo(j) && xk[j] <= up(j))) return false;
    if (kg && g_violation(G, h, kg, xk) > row_tol) return false;
    for (Index i = 0; i < m; ++i) {
      const double v = A.m().row(i).dot(xk) - r(i);
      if (codes[i] >= 4 && (codes[i] == 5 ? 1.0 : -1.0) * v < beta[i]) return false;
      if (codes[i] == 1 && std::fabs(v) > beta[i]) return false;
    }
    return true;
  }

  // _status: None if no row is relaxed beyond STATUS_TOL, else the worst excess by kind
  // (track, torque, actuator) for the reference's wording.
  py::object status(const py::handle& res_) {
    View res = view(res_, m, 1, "residual");
    double worst[4];
    if (status_core(res, worst) == 0) return py::none();
    return py::make_tuple(worst[1], worst[2], worst[3]);
  }

  // _status's decision: 0 optimal, 1 torque relaxed, 2 tracking relaxed (worst excess per
  // kind in ``worst``: soft, track, torque, actuator).
  int status_core(const View& res, double* worst) const {
    for (int k = 0; k < 4; ++k) worst[k] = 0.0;
    for (Index i = 0; i < m; ++i) {
      const double x = std::fabs(res(i)) - beta[i];
      if (x > worst[kind[i]]) worst[kind[i]] = x;
    }
    if (worst[1] > status_tol) return 2;
    return worst[2] > status_tol || worst[3] > status_tol ? 1 : 0;
  }
};


// ---- DAQP in the kernel (uamqp/qp/backends.py DaqpBackend; src/kernel/daqp) -------------
// DAQP 0.11.0 (the daqp wheel's own C sources, vendored) on one QpProblem's packed arrays,
// called as DaqpBackend calls the wheel's daqp.solve: the simple bounds first, then [A; C],
// sense 5 on the equality rows, primal_tol 1e-10, eq_reduction -1, the other settings DAQP's
// defaults; warm-started from the last optimum's multipliers (daqp_dual_init_active on a copy
// of the sense, then daqp_quadprog: the wheel's dual_start), a failed warm solve repeated
// cold. The wheel's Python wrapper costs ~16 us a call on a 17-variable problem, the solve
// ~3 us (docs/compiled-step.md); tests/test_kernel_daqp.py pins this build to the wheel.
struct DaqpSolver {
  py::object P_o, c_o, Ad_o, bu_o, bl_o;  // the problem's arrays, held
  View P, c, Ad, bu, bl;
  int N, me, mi, m;
  std::vector<int> sense0, sense;
  Vec x, lam, lam_new;
  bool has_lam = false;
  double iterations = std::numeric_limits<double>::quiet_NaN();
  DAQPSettings settings;

  DaqpSolver(Index N_, Index me_, Index mi_, py::object P_, py::object c_, py::object Ad_,
             py::object bu_, py::object bl_, double primal_tol, int eq_reduction)
      : P_o(std::move(P_)), c_o(std::move(c_)), Ad_o(std::move(Ad_)), bu_o(std::move(bu_)),
        bl_o(std::move(bl_)), N((int)N_), me((int)me_), mi((int)mi_), m((int)(N_ + me_ + mi_)) {
    if (N_ <= 0 || me_ < 0 || mi_ < 0) throw std::invalid_argument("DaqpSolver: sizes");
    P = view(P_o, N, N, "P"), c = view(c_o, N, 1, "c"), Ad = view(Ad_o, me + mi, N, "Ad");
    bu = view(bu_o, m, 1, "bu"), bl = view(bl_o, m, 1, "bl");
    // DAQP reads row-major H and A with unit strides: the QpProblem's own layout
    if (P.cs != 1 || P.rs != N || c.rs != 1 || (me + mi && (Ad.cs != 1 || Ad.rs != N)) ||
        bu.rs != 1 || bl.rs != 1)
      throw std::invalid_argument("DaqpSolver: the arrays are not C-contiguous");
    sense0.assign(m, 0);
    for (int i = N; i < N + me; ++i) sense0[i] = 5;  // equality rows (DAQP_ACTIVE + IMMUTABLE)
    sense = sense0;
    x.resize(N), lam.resize(m), lam_new.resize(m);
    daqp_default_settings(&settings);
    settings.primal_tol = primal_tol;
    settings.eq_reduction = eq_reduction;
  }

  // The problem as DAQP reads it, with the sense in ``sense``.
  DAQPProblem problem() {
    return {N, m, N, P.p, c.p, me + mi ? Ad.p : nullptr, bu.p, bl.p, sense.data(), nullptr, 0, 0};
  }

  // One daqp_quadprog from the sense in ``sense``: x and lam_new; (exitflag, iterations).
  std::pair<int, int> run() {
    DAQPProblem qp = problem();
    DAQPResult res = {x.data(), lam_new.data(), 0, 0, 0, 0, 0, 0, 0};
    daqp_quadprog(&res, &qp, &settings);
    return {res.exitflag, res.iter};
  }

  // DaqpBackend.solve without its state change: exitflag (1: x, lam_new and iterations are
  // the optimum's); the warm-start multipliers untouched (``commit`` / ``drop``).
  int solve_core() {
    double warm = 0.0;
    if (has_lam) {
      sense = sense0;
      DAQPProblem qp = problem();
      daqp_dual_init_active(&qp, lam.data());
      auto [flag, it] = run();
      if (flag == 1) {
        iterations = it;
        return 1;
      }
      warm = it;
    }
    sense = sense0;
    auto [flag, it] = run();
    iterations = warm + it;
    return flag;
  }
  void commit() { lam = lam_new, has_lam = true; }
  void drop() { has_lam = false; }

  // DaqpBackend.solve: (x copy or None, exitflag, iterations); the multipliers kept on an
  // optimum, dropped on a failure.
  py::tuple solve() {
    const int flag = solve_core();
    if (flag != 1) {
      drop();
      return py::make_tuple(py::none(), flag, iterations);
    }
    commit();
    py::array_t<double> xo(N);
    std::copy(x.data(), x.data() + N, xo.mutable_data());
    return py::make_tuple(xo, flag, iterations);
  }
  py::object multipliers() const {
    if (!has_lam) return py::none();
    py::array_t<double> out(m);
    std::copy(lam.data(), lam.data() + m, out.mutable_data());
    return out;
  }
};


// ---- The planner's whole step (uamqp/core/planner.py, _Loop.step; compiled_loop) ----------
// One Euler step composed from the pieces above, exactly as the planner composes them in
// Python: State (after Pinocchio's calls, made by the caller), the task command
// v_task = S (v_d + K (p_d - p)), the method's step (MethodStep: gj / egj's rows and min-norm
// solve; the QP's rows, viable box, KKT shortcut and, past it, the Python StepQp.solve), the
// rate check (uamqp/core/result.py RateCheck), Rates, the integration and X + X' dt (Eq. 33).
// A step that is not plainly taken (singular, non-finite, not viable, failed, a rate past its
// limit, a state that is not finite after it) writes nothing: the planner's Python route then
// takes that step and words its status.

// What a method's step gives the loop.
struct StepOut {
  Vec dq, base;
  double track = 0, torque = 0, cond = 0, build_s = 0, solve_s = 0, source = 0, iters = 0;
  PyObject* status = nullptr;  // a StepStatus value (str), borrowed from the step
  const Vec* res = nullptr;    // the task rows' residuals A dq - rhs (the step's own vector)
};

struct MethodStep {
  std::shared_ptr<State> st;
  py::object rows_obj;
  Rows* rows = nullptr;
  Index n = 0;
  std::vector<double> inv;  // 1 / dq_max per joint (0: no limit)
  double rate_tol = 0;

  MethodStep(std::shared_ptr<State> s, py::object rows_, std::vector<double> inv_, double tol)
      : st(std::move(s)), rows_obj(std::move(rows_)), inv(std::move(inv_)), rate_tol(tol) {
    rows = rows_obj.cast<Rows*>();
    if (rows->st != st) throw std::invalid_argument("MethodStep: the rows of another state");
    n = st->nv - st->nb;
    if ((Index)inv.size() != n) throw std::invalid_argument("MethodStep: one limit per joint");
  }
  virtual ~MethodStep() = default;

  // Step from v_task, X (13,), R_B and q (nq,); false: not plainly taken (nothing committed).
  virtual bool solve(const Vec& vt, const double* xs, const Mat3& RB, const double* q,
                     StepOut& out) = 0;
  virtual void commit(const Vec& dq) { (void)dq; }
  // The step's limit violation (the method's StepResult.limit_violation) of the rates dq
  // just solved, before commit: 0 for a method without joint limits (gj, egj).
  virtual double violation(const Vec& dq) const { (void)dq; return 0.0; }

  // RateCheck.mark's rate_ratio of a step whose rates passed rates_ok: max_i |dq_i| /
  // dq_max_i over the limited joints (0 for zero rates), NaN when no joint has a limit.
  double rate_ratio(const Vec& dq) const {
    double best = 0.0;
    bool limited = false;
    for (Index i = 0; i < n; ++i) {
      const double inv_i = inv[(size_t)i];
      limited = limited || inv_i != 0.0;
      const double r = std::fabs(dq[i]) * inv_i;
      if (r > best) best = r;
    }
    return limited ? best : std::numeric_limits<double>::quiet_NaN();
  }

  // RateCheck.mark: finite rates within 1 + tol of every limit (none: NaN, which passes).
  bool rates_ok(const Vec& dq) const {
    for (Index i = 0; i < n; ++i)
      if (!std::isfinite(dq[i])) return false;
    return !(rate_ratio(dq) > 1.0 + rate_tol);
  }

  // The task rows' residual norms (row_residuals): EE rows, then the torque rows (NaN: none).
  void norms(const Vec& res, StepOut& out) const {
    const Index ne = rows->n_ee, nt = res.size() - ne;
    out.track = res.head(ne).norm();
    out.torque = nt ? res.tail(nt).norm() : std::numeric_limits<double>::quiet_NaN();
  }
};

// gj / egj (ExactMethod.solve with the compiled rows).
struct ExactStep : MethodStep {
  bool use_tau;
  double singular;
  py::object solved;

  ExactStep(std::shared_ptr<State> s, py::object rows_, bool use_tau_, double singular_,
            std::vector<double> inv_, double tol, py::object solved_)
      : MethodStep(std::move(s), std::move(rows_), std::move(inv_), tol), use_tau(use_tau_),
        singular(singular_), solved(std::move(solved_)) {
    if ((use_tau ? rows->m : rows->n_ee) > n)
      throw std::invalid_argument("ExactStep: more rows than arm DOF");
  }

  bool solve(const Vec& vt, const double* xs, const Mat3& RB, const double* q,
             StepOut& out) override {
    (void)q;
    auto t0 = std::chrono::steady_clock::now();
    rows->build_core(xs, 1, RB);
    const double cond = rows->exact_core(vt, Vec3(xs[10], xs[11], xs[12]), use_tau);
    auto t1 = std::chrono::steady_clock::now();
    if (!(cond <= singular)) return false;
    norms(rows->res, out);
    if (!std::isfinite(out.track + (use_tau ? out.torque : 0.0))) return false;
    if (!rates_ok(rows->dq)) return false;
    out.dq = rows->dq, out.base = rows->base, out.cond = cond, out.build_s = 0.0;
    out.res = &rows->res;
    out.solve_s = std::chrono::duration<double>(t1 - t0).count();
    out.source = out.iters = std::numeric_limits<double>::quiet_NaN();
    out.status = solved.ptr();
    return true;
  }
};

// The QP step without limit objects or a posture term (QpMethod.solve): the rows and their
// rhs (Eqs. 26, 34), the viable box, the KKT shortcut, and past a declined shortcut the
// Python StepQp.solve_declined (``qp_solve(A, r, lower, upper)`` -> QpAnswer: its backends,
// hierarchy, polish and fallback as they are; StepQp.solve when the shortcut is off); then
// the base rate and residuals.
struct QpStep : MethodStep {
  py::object via_obj, qpk_obj, qp_solve, optimal;
  Viability* via;
  StepQpKernel* qpk;
  std::vector<Index> sel, arm_iq;
  bool all_rows, use_shortcut;
  std::vector<PyObject*> usable;  // the usable StepStatus values (borrowed, held by usable_)
  py::list usable_;
  py::array_t<double> A_arr, r_arr, lo_arr, up_arr, c_arr;
  View A_use, r_use, lo, up, c0, dq_prev;
  Vec rhs, theta, res, dqv, res_qp;
  Index ms;
  // DAQP in the kernel past a declined shortcut (None: the Python solve), the status values
  // of its answers (optimal, torque relaxed, tracking relaxed), the one to commit
  py::object daqp_obj;
  DaqpSolver* daqp = nullptr;
  PyObject* by_status[3] = {nullptr, nullptr, nullptr};
  py::tuple by_status_;
  bool daqp_pending = false, res_from_qp = false;

  QpStep(std::shared_ptr<State> s, py::object rows_, py::object via_, py::object qpk_,
         std::vector<Index> sel_, std::vector<Index> arm_iq_, const py::handle& dq_prev_,
         std::vector<double> inv_, double tol, bool use_shortcut_, py::object qp_solve_,
         py::object optimal_, py::list usable_values, py::object daqp_, py::tuple statuses)
      : MethodStep(std::move(s), std::move(rows_), std::move(inv_), tol), via_obj(std::move(via_)),
        qpk_obj(std::move(qpk_)), qp_solve(std::move(qp_solve_)), optimal(std::move(optimal_)),
        sel(std::move(sel_)), arm_iq(std::move(arm_iq_)), use_shortcut(use_shortcut_),
        usable_(std::move(usable_values)), daqp_obj(std::move(daqp_)),
        by_status_(std::move(statuses)) {
    via = via_obj.cast<Viability*>();
    qpk = qpk_obj.cast<StepQpKernel*>();
    ms = (Index)sel.size();
    if (via->n != n || qpk->n != n || qpk->m != ms || (Index)arm_iq.size() != n)
      throw std::invalid_argument("QpStep: sizes of the box, the QP and the rows differ");
    if (py::len(by_status_) != 3)
      throw std::invalid_argument("QpStep: three status values (optimal, torque, tracking relaxed)");
    for (int i = 0; i < 3; ++i)  // None: not usable (the Python route words the stop)
      by_status[i] = by_status_[i].is_none() ? nullptr : by_status_[i].ptr();
    if (!daqp_obj.is_none()) {
      daqp = daqp_obj.cast<DaqpSolver*>();
      if (daqp->N != n + 2 * ms || daqp->me + daqp->mi < ms)
        throw std::invalid_argument("QpStep: DAQP's problem is not this QP's");
    }
    for (Index i : sel)
      if (i < 0 || i >= rows->m) throw std::invalid_argument("QpStep: a row outside the task's");
    all_rows = ms == rows->m;
    for (Index i = 0; all_rows && i < ms; ++i) all_rows = sel[(size_t)i] == i;
    for (auto h : usable_) usable.push_back(h.ptr());
    A_arr = py::array_t<double>({ms, n}), r_arr = py::array_t<double>(ms);
    lo_arr = py::array_t<double>(n), up_arr = py::array_t<double>(n), c_arr = py::array_t<double>(n);
    A_use = view(A_arr, ms, n, "A"), r_use = view(r_arr, ms, 1, "r");
    lo = view(lo_arr, n, 1, "lower"), up = view(up_arr, n, 1, "upper"), c0 = view(c_arr, n, 1, "c");
    for (Index j = 0; j < n; ++j) c0(j) = 0.0;
    dq_prev = view(dq_prev_, n, 1, "dq_prev");
    rhs.resize(rows->m), theta.resize(n), res.resize(rows->m), dqv.resize(n), res_qp.resize(ms);
  }

  bool solve(const Vec& vt, const double* xs, const Mat3& RB, const double* q,
             StepOut& out) override {
    auto t0 = std::chrono::steady_clock::now();
    daqp_pending = res_from_qp = false;
    rows->build_core(xs, 1, RB);
    auto c = rows->P.m().col(n);
    const Index ne = rows->n_ee, nt = rows->n_tau;
    rhs.head(ne) = vt - c.head(ne);  // Eq. 26
    if (nt) rhs.tail(nt) = rows->R_sel.m() * Vec3(xs[10], xs[11], xs[12]) - c.tail(nt);  // Eq. 34
    auto A = rows->A.m();
    double sum = 0.0;
    for (Index i = 0; i < ms; ++i) {
      const Index k = sel[(size_t)i];
      for (Index j = 0; j < n; ++j) sum += (A_use(i, j) = A(k, j));
      sum += (r_use(i) = rhs[k]);
    }
    if (!std::isfinite(sum)) return false;  // the reference words it
    double pv[64];
    std::vector<double> pbig;
    double* p = pv;
    if (n > 64) pbig.resize(n), p = pbig.data();
    for (Index j = 0; j < n; ++j) theta[j] = q[arm_iq[(size_t)j]], p[j] = dq_prev(j);
    if (!via->box_core(theta.data(), p, lo, up)) return false;
    auto t1 = std::chrono::steady_clock::now();
    py::object ans;  // the Python answer past a declined shortcut
    if (use_shortcut) {
      const int got = qpk->shortcut_core(A_use, r_use, lo, up, c0, py::none(), py::none());
      if (got == StepQpKernel::REFERENCE) return false;
      if (got == StepQpKernel::ACCEPTED) {
        dqv = qpk->xv;
        out.status = optimal.ptr();
        out.source = 0.0;  // SHORTCUT
        out.iters = std::numeric_limits<double>::quiet_NaN();
        qpk->pend_state = StepQpKernel::EMPTY;
      }
      if (got == StepQpKernel::REJECTED && !warm_step(out) && !(daqp && daqp_step(out)))
        ans = qp_solve(A_arr, r_arr, lo_arr, up_arr);  // it leaves its answer's set pending
      if (res_from_qp && !out.status) return false;  // the Python route words the stop
      if (res_from_qp)
        qpk->remember_core(dqv, A_use, r_use, lo, up, View(), View(), 0);
    } else {
      ans = qp_solve(A_arr, r_arr, lo_arr, up_arr);
    }
    // the solve's time: the shortcut and, past it, the Python solve (StepQp.solve's measure)
    out.solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (ans) {
      py::object dq_o = ans.attr("dq");
      if (dq_o.is_none()) return false;
      py::object status_v = ans.attr("status").attr("value");
      PyObject* sv = nullptr;
      for (PyObject* u : usable)
        if (PyObject_RichCompareBool(status_v.ptr(), u, Py_EQ) == 1) sv = u;
      if (!sv) return false;
      using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
      auto d = dq_o.cast<Arr>();
      if (d.ndim() != 1 || d.shape(0) != n) throw std::invalid_argument("QpStep: the answer's dq is not (n,)");
      for (Index j = 0; j < n; ++j) dqv[j] = d.data()[j];
      out.status = sv;
      const double src = ans.attr("source").cast<double>();
      out.source = src >= 0 ? src : std::numeric_limits<double>::quiet_NaN();
      out.iters = ans.attr("iterations").cast<double>();
      if (all_rows) {
        auto rr = ans.attr("residual").cast<Arr>();
        if (rr.ndim() != 1 || rr.shape(0) != ms) throw std::invalid_argument("QpStep: the answer's residual is not (m,)");
        for (Index i = 0; i < ms; ++i) res[i] = rr.data()[i];
      }
    }
    if (res_from_qp && all_rows) {
      res = res_qp;  // StepQp._check's (DAQP) or _warm's residual
    } else if (!ans || !all_rows) {  // the shortcut's residual A x - r, row by row as the kernel's
      if (all_rows) {
        for (Index i = 0; i < ms; ++i) res[i] = A_use.m().row(i).dot(dqv) - r_use(i);
      } else {
        res.noalias() = A * dqv;
        res -= rhs;
      }
    }
    norms(res, out);
    if (!rates_ok(dqv)) return false;
    auto w = rows->W.m();
    out.base = w.col(n);
    out.base.noalias() -= w.leftCols(n) * dqv;  // v_b = v_free - X dq (Eqs. 23-24)
    out.dq = dqv;
    out.res = &res;
    out.cond = std::numeric_limits<double>::quiet_NaN();
    out.build_s = std::chrono::duration<double>(t1 - t0).count();
    return true;
  }

  // StepQp._backends for DAQP as the QP's backend, in the kernel: the problem's numbers
  // (set_step), DAQP, the answer's check and status; true: the step's dq in dqv, res_qp.
  // false (DAQP failed, or the check did not pass): StepQp.solve_declined then runs the step
  // from the same warm start (the multipliers change only when the step is taken: commit).
  // StepQp._warm in the kernel: the last committed step's active set, solved exactly and
  // certified; true: the step's dq in dqv, res_qp (source WARM_SET, no backend called).
  bool warm_step(StepOut& out) {
    if (qpk->warm_core(A_use, r_use, lo, up, c0, View(), View(), 0) != StepQpKernel::ACCEPTED)
      return false;
    for (Index i = 0; i < ms; ++i) res_qp[i] = A_use.m().row(i).dot(qpk->xk) - r_use(i);
    double worst[4];
    out.status = by_status[qpk->status_core(column(res_qp.data(), ms), worst)];  // null: unusable
    dqv = qpk->xk;
    out.source = 1.0;  // WARM_SET
    out.iters = std::numeric_limits<double>::quiet_NaN();
    res_from_qp = true;
    return true;
  }

  bool daqp_step(StepOut& out) {
    qpk->set_step_core(A_use, r_use, lo, up, nullptr, View(), View(), 0, daqp->Ad, daqp->bu,
                       daqp->bl, daqp->c, daqp->me, 0);
    if (daqp->solve_core() != 1) return false;
    const View x = column(daqp->x.data(), daqp->N);
    if (!all_finite(x)) return false;
    if (!qpk->check_core(x, A_use, r_use, lo, up, nullptr, nullptr, dqv.data(), res_qp.data()))
      return false;
    double worst[4];
    out.status = by_status[qpk->status_core(column(res_qp.data(), ms), worst)];
    if (!out.status) return false;
    out.source = 2.0;  // BACKEND
    out.iters = daqp->iterations;
    daqp_pending = res_from_qp = true;
    return true;
  }

  // ViabilityBounds.step_violation(theta, dq, dq_prev) of the step just solved (theta: its
  // arm coordinates, set by solve; dq_prev: the last committed rates, not yet this step's).
  double violation(const Vec& dq) const override {
    double pv[64];
    std::vector<double> pbig;
    double* p = pv;
    if (n > 64) pbig.resize(n), p = pbig.data();
    for (Index j = 0; j < n; ++j) p[j] = dq_prev(j);
    return via->step_violation_core(theta.data(), dq.data(), p);
  }

  void commit(const Vec& dq) override {
    for (Index j = 0; j < n; ++j) dq_prev(j) = dq[j];
    if (daqp_pending) daqp->commit(), daqp_pending = false;
    qpk->commit_set();
  }
};

// TaskCommand's v_task of the position rows ``pos``: v_d + K (p_d - p), K = ``gain`` (1/s).
void task_velocity(const std::vector<Index>& pos, double gain, const double* pd,
                   const double* vd, const Vec3& ee, Vec& vt) {
  for (size_t i = 0; i < pos.size(); ++i) {
    const Index j = pos[i];
    vt[(Index)i] = gain != 0.0 ? vd[j] + gain * (pd[j] - ee[j]) : vd[j];
  }
}

struct PlanLoop {
  std::shared_ptr<State> st;
  std::shared_ptr<MethodStep> step;
  py::object rates_obj;
  Rates* rates;
  bool ff, use_R_root;
  double dt, gain;
  std::vector<Index> pos;
  View R_B, r_B, ee;
  Index nq, nv, nb, n;
  py::array_t<double> q_next, x_next;
  Vec qc, qn, v, vt;
  StepOut out;

  PlanLoop(std::shared_ptr<State> s, std::shared_ptr<MethodStep> step_, py::object rates_,
           double dt_, double gain_, std::vector<Index> pos_, bool use_R_root_,
           const py::handle& R_B_, const py::handle& r_B_, const py::handle& ee_, Index nq_)
      : st(std::move(s)), step(std::move(step_)), rates_obj(std::move(rates_)),
        use_R_root(use_R_root_), dt(dt_), gain(gain_), pos(std::move(pos_)) {
    rates = rates_obj.cast<Rates*>();
    if (step->st != st || rates->st != st)
      throw std::invalid_argument("PlanLoop: the step and rates of another state");
    ff = st->ff, nv = st->nv, nb = st->nb, n = nv - nb, nq = nq_;
    if (nq != (ff ? nv + 1 : nv)) throw std::invalid_argument("PlanLoop: nq is not the state's");
    if ((Index)pos.size() != step->rows->n_ee) throw std::invalid_argument("PlanLoop: pos != n_ee rows");
    for (Index i : pos)
      if (i < 0 || i >= 3) throw std::invalid_argument("PlanLoop: a position row outside 0..2");
    R_B = view(R_B_, 3, 3, "R_B"), r_B = view(r_B_, 3, 1, "r_B"), ee = view(ee_, 3, 1, "ee");
    q_next = py::array_t<double>(nq), x_next = py::array_t<double>(13);
    qc.resize(nq), qn.resize(nq), v.resize(nv), vt.resize((Index)pos.size());
  }

  struct Record {
    View q, h, ee, des, dtheta, source, iters;
    PyObject** status;
  };

  // Step k from (q, X) and the sample (p_d, v_d): q_next / x_next and the record written;
  // false if the step is not plainly taken (nothing written).
  bool step_core(Index k, const View& q, const View& x, const View* ju, const double* pd,
                 const double* vd, Record& rec) {
    st->update_core(ju);
    Vec3 e(ee(0), ee(1), ee(2));
    task_velocity(pos, gain, pd, vd, e, vt);
    double xs[13];
    for (int i = 0; i < 13; ++i) xs[i] = x(i);
    for (Index i = 0; i < nq; ++i) qc[i] = q(i);
    const Mat3 RB = R_B.m();
    if (!step->solve(vt, xs, RB, qc.data(), out)) return false;
    v.head(nb) = out.base;
    v.tail(n) = out.dq;
    double r[23];
    rates->rates_core(v, xs, xs + 6, Vec3::Zero(), RB, Vec3(r_B(0), r_B(1), r_B(2)), e, r);
    if (ff) {
      Mat3 Rr = use_R_root ? Mat3(st->R_u.m())
                           : Eigen::Quaterniond(qc[6], qc[3], qc[4], qc[5]).toRotationMatrix();
      integrate_ff_core(qc.data(), nq, v.data(), dt, Rr, qn.data());
    } else {
      for (Index i = 0; i < nq; ++i) qn[i] = qc[i] + v[i] * dt;
    }
    double xn[13];
    for (int i = 0; i < 10; ++i) xn[i] = r[i] * dt + xs[i];
    for (int i = 0; i < 3; ++i) xn[10 + i] = r[10 + i] * dt + r[13 + i];  // Eq. 33
    double fin = qn.squaredNorm();
    for (int i = 0; i < 13; ++i) fin += xn[i] * xn[i];
    if (!std::isfinite(fin)) return false;
    step->commit(out.dq);
    for (Index i = 0; i < nq; ++i) rec.q(k, i) = qc[i];
    for (int i = 0; i < 6; ++i) rec.h(k, i) = xs[i];
    for (int i = 0; i < 3; ++i) rec.ee(k, i) = e[i], rec.des(k, i) = pd[i];
    for (Index i = 0; i < n; ++i) rec.dtheta(k, i) = out.dq[i];
    rec.source(k) = out.source, rec.iters(k) = out.iters;
    PyObject* old = rec.status[k];
    Py_INCREF(out.status);
    rec.status[k] = out.status;
    Py_XDECREF(old);
    double* qd = q_next.mutable_data();
    double* xd = x_next.mutable_data();
    for (Index i = 0; i < nq; ++i) qd[i] = qn[i];
    for (int i = 0; i < 13; ++i) xd[i] = xn[i];
    return true;
  }

  static double seconds(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(t.time_since_epoch()).count();
  }

  static PyObject** object_column(const py::handle& a, Index K) {
    PyObject* o = a.ptr();
    if (!py::detail::npy_api::get().PyArray_Check_(o)) throw std::invalid_argument("rec status: not a numpy array");
    auto* ap = py::detail::array_proxy(o);
    auto* d = py::detail::array_descriptor_proxy(ap->descr);
    if (d->type_num != 17 /* NPY_OBJECT */ || ap->nd != 1 || ap->dimensions[0] != K ||
        ap->strides[0] != (Py_intptr_t)sizeof(PyObject*))
      throw std::invalid_argument("rec status: a contiguous (K,) object array");
    return reinterpret_cast<PyObject**>(ap->data);
  }

  // Steps k0, k0 + 1, ... < k_end from (q, X) while each is plainly taken, as the planner's
  // loop runs them, recorded into the plan's arrays rec = (q, h, ee, ee_des, dtheta, status,
  // qp_source, qp_iterations): kin(q) makes Pinocchio's calls (RobotState.compute_kinematics),
  // jac() gives J_u on a base that is not a free flyer; samples (K, 9): (p_d, v_d, a_d) per
  // step; each step's (tracking, torque, cond, build s, solve s) appended to ``steps``, its
  // loop time (s, from its start to the next's) into ``loop_time``; progress(k / n_steps)
  // every ``report`` steps (None: never). t0: step k0's start on perf_counter's clock
  // (CLOCK_MONOTONIC, as steady_clock here). Returns (the first step not taken, its start
  // time): k_end when every step ran (then the time the run ended).
  py::tuple run(Index k0, Index k_end, const py::handle& q0, const py::handle& x0,
                const py::handle& samples, py::tuple rec_, py::list steps, py::list loop_time,
                const py::object& kin, const py::object& jac, const py::object& progress,
                Index report, Index n_steps, double t0) {
    if (rec_.size() != 8) throw std::invalid_argument("PlanLoop.run: rec has 8 arrays");
    if (!py::isinstance<py::array>(rec_[0])) throw std::invalid_argument("rec q: not a numpy array");
    const Index K = py::reinterpret_borrow<py::array>(rec_[0]).shape(0);
    Record rec{view(rec_[0], K, nq, "rec q"), view(rec_[1], K, 6, "rec h"),
               view(rec_[2], K, 3, "rec ee"), view(rec_[3], K, 3, "rec ee_des"),
               view(rec_[4], K, n, "rec dtheta"), view(rec_[6], K, 1, "rec qp_source"),
               view(rec_[7], K, 1, "rec qp_iterations"), object_column(rec_[5], K)};
    if (k0 < 0 || k_end > K || k0 > k_end) throw std::invalid_argument("PlanLoop.run: steps outside the record");
    if (report < 1) throw std::invalid_argument("PlanLoop.run: report < 1");
    if ((Index)py::len(loop_time) < K) throw std::invalid_argument("PlanLoop.run: loop_time shorter than the record");
    View S = view(samples, K, 9, "samples");
    py::object q = py::reinterpret_borrow<py::object>(q0), x = py::reinterpret_borrow<py::object>(x0);
    const double denom = (double)std::max<Index>(n_steps, 1);
    double t_prev = t0;
    for (Index k = k0; k < k_end; ++k) {
      const double t_start = k > k0 ? seconds(std::chrono::steady_clock::now()) : t0;
      if (k > k0) loop_time[(size_t)(k - 1)] = t_start - t_prev;
      t_prev = t_start;
      kin(q);
      View qv = view(q, nq, 1, "q"), xv = view(x, 13, 1, "x");
      View ju;
      if (!ff) ju = view(jac(), 6, nv, "J_u");
      double pd[3] = {S(k, 0), S(k, 1), S(k, 2)}, vd[3] = {S(k, 3), S(k, 4), S(k, 5)};
      if (!step_core(k, qv, xv, ff ? nullptr : &ju, pd, vd, rec)) return py::make_tuple(k, t_start);
      steps.append(py::make_tuple(out.track, out.torque, out.cond, out.build_s, out.solve_s));
      q = q_next, x = x_next;
      if (!progress.is_none() && k % report == 0) progress((double)k / denom);
    }
    const double t_end = seconds(std::chrono::steady_clock::now());
    if (k_end > k0) loop_time[(size_t)(k_end - 1)] = t_end - t_prev;
    return py::make_tuple(k_end, t_end);
  }
};

// ---- The closed-loop controller's step (uamqp/core/closed_loop.py) -----------------------
// ClosedLoopController.step on the measured (q, v), without a held payload or orientation
// rows: Pinocchio's calls (made by the caller's ``kin`` / ``jac``), the state, the measured
// momentum h = A_B v, Eq. 31's dK_arm/dt = tau_arm,B - v_B x L_arm, the zero-torque target
// K*_k = K*_{k-1} + dK dt (Eq. 33; K*_0 the measured K_arm), v_task = S (v_d + K (p_d - p))
// and the method's step (MethodStep). A step it does not plainly take changes nothing (the
// target and the method's warm starts untouched): the Python step then takes it and words
// its status.
struct ControlStep {
  std::shared_ptr<State> st;
  std::shared_ptr<MethodStep> step;
  double dt, gain;
  std::vector<Index> pos, iv_arm;
  View R_B, ee;
  Index nq, nv, nb, n;
  Vec vv, vt, qc;
  StepOut out;

  ControlStep(std::shared_ptr<State> s, std::shared_ptr<MethodStep> step_, double dt_,
              double gain_, std::vector<Index> pos_, std::vector<Index> iv_arm_,
              const py::handle& R_B_, const py::handle& ee_, Index nq_)
      : st(std::move(s)), step(std::move(step_)), dt(dt_), gain(gain_), pos(std::move(pos_)),
        iv_arm(std::move(iv_arm_)), nq(nq_) {
    if (step->st != st) throw std::invalid_argument("ControlStep: the step of another state");
    nv = st->nv, nb = st->nb, n = nv - nb;
    if (nq != (st->ff ? nv + 1 : nv)) throw std::invalid_argument("ControlStep: nq is not the state's");
    if ((Index)pos.size() != step->rows->n_ee) throw std::invalid_argument("ControlStep: pos != n_ee rows");
    for (Index i : pos)
      if (i < 0 || i >= 3) throw std::invalid_argument("ControlStep: a position row outside 0..2");
    if ((Index)iv_arm.size() != n) throw std::invalid_argument("ControlStep: one v index per joint");
    for (Index i : iv_arm)
      if (i < 0 || i >= nv) throw std::invalid_argument("ControlStep: an arm index outside v");
    R_B = view(R_B_, 3, 3, "R_B"), ee = view(ee_, 3, 1, "ee");
    vv.resize(nv), vt.resize((Index)pos.size()), qc.resize(nq);
  }

  // (dq, base rate, residuals, status, condition, build s, solve s, source, iterations,
  // tracking residual norm, torque residual norm (NaN: no torque rows), limit violation,
  // rate ratio): the StepResult's numbers (IkMethod.compiled_result), ``target`` (3,)
  // advanced (set first from the measured K_arm when ``has_target`` is false) and the step
  // committed to the method; None: not plainly taken, nothing changed.
  py::object run(const py::handle& q_, const py::handle& v_, const py::object& dtheta_,
                 const py::handle& pd_, const py::handle& vd_, const py::handle& target_,
                 bool has_target, const py::object& kin, const py::object& jac) {
    View q = view(q_, nq, 1, "q"), v = view(v_, nv, 1, "v"), pd = view(pd_, 3, 1, "p_d");
    View vd = view(vd_, 3, 1, "v_d"), target = view(target_, 3, 1, "target");
    for (Index i = 0; i < nv; ++i) vv[i] = v(i);
    if (!dtheta_.is_none()) {
      View dth = view(dtheta_, n, 1, "dtheta_applied");
      for (Index j = 0; j < n; ++j) vv[iv_arm[(size_t)j]] = dth(j);
    }
    kin(q_);
    View ju;
    if (!st->ff) ju = view(jac(), 6, nv, "J_u");
    st->update_core(st->ff ? nullptr : &ju);
    double xs[13] = {0.0};
    Eigen::Map<Vec> h(xs, 6);
    h.noalias() = st->A_B.m() * vv;  // the measured momentum [L; K_B]
    const Vec3 v_B = st->J_B.m().topRows(3) * vv, L_arm = st->H_arm.m().topRows(3) * vv;
    const Vec3 rate = Vec3(st->grav(3), st->grav(4), st->grav(5)) - v_B.cross(L_arm);  // Eq. 31
    Vec3 k0(target(0), target(1), target(2));
    if (!has_target) k0 = st->H_arm.m().bottomRows(3) * vv;
    for (int i = 0; i < 3; ++i) xs[10 + i] = k0[i] + rate[i] * dt;  // Eq. 33, integrated
    const double pdv[3] = {pd(0), pd(1), pd(2)}, vdv[3] = {vd(0), vd(1), vd(2)};  // any strides
    task_velocity(pos, gain, pdv, vdv, Vec3(ee(0), ee(1), ee(2)), vt);
    for (Index i = 0; i < nq; ++i) qc[i] = q(i);
    if (!step->solve(vt, xs, R_B.m(), qc.data(), out)) return py::none();
    const double viol = step->violation(out.dq), ratio = step->rate_ratio(out.dq);
    step->commit(out.dq);
    for (int i = 0; i < 3; ++i) target(i) = xs[10 + i];
    return py::make_tuple(new_vec(out.dq), new_vec(out.base), new_vec(*out.res),
                          py::reinterpret_borrow<py::object>(out.status), out.cond, out.build_s,
                          out.solve_s, out.source, out.iters, out.track, out.torque, viol,
                          ratio);
  }
};

}  // namespace

PYBIND11_MODULE(step_kernel, mod) {
  mod.doc() = "Compiled glue of one core IK step (Eigen); the numpy code is the reference.";
  py::class_<State, std::shared_ptr<State>>(mod, "State")
      .def(py::init<Index, Index, bool, py::handle, py::handle, double, double, double, py::handle,
                    py::handle, py::handle, py::handle, py::handle, py::handle, py::handle, py::handle,
                    py::handle>())
      .def("update", &State::update, py::arg("J_u") = py::none());
  py::class_<Rows>(mod, "Rows")
      .def(py::init<std::shared_ptr<State>, py::handle, std::vector<Index>,
                    std::vector<Index>, py::handle, py::handle, py::handle, py::handle, py::handle>())
      .def("build", &Rows::build)
      .def("exact", &Rows::exact);
  py::class_<Rates>(mod, "Rates")
      .def(py::init<std::shared_ptr<State>, double, double, double, py::handle, double, double, double, double, py::handle, py::handle, py::handle,
                    py::handle>())
      .def("rates", &Rates::rates);
  py::class_<Viability>(mod, "Viability")
      .def(py::init<double, double, double, double, std::vector<double>, std::vector<double>,
                    std::vector<double>, std::vector<double>, std::vector<double>,
                    std::vector<double>>())
      .def("box", &Viability::box)
      .def("step_violation", &Viability::step_violation);
  py::class_<StepQpKernel>(mod, "StepQpKernel")
      .def(py::init<Index, std::vector<Index>, std::vector<Index>, std::vector<Index>,
                    std::vector<Index>, std::vector<int>, std::vector<double>, std::vector<double>,
                    std::vector<double>, std::vector<double>, double, double, double>())
      .def("shortcut", &StepQpKernel::shortcut)
      .def("check", &StepQpKernel::check)
      .def("set_step", &StepQpKernel::set_step)
      .def("status", &StepQpKernel::status)
      .def("set_polish", &StepQpKernel::set_polish)
      .def("polish_x", &StepQpKernel::polish_x)
      .def("polish_dq", &StepQpKernel::polish_dq)
      .def("certify", &StepQpKernel::certify)
      .def("remember", &StepQpKernel::remember)
      .def("commit_set", &StepQpKernel::commit_set)
      .def("reset_set", &StepQpKernel::reset_set)
      .def("forget", &StepQpKernel::forget)
      .def("warm", &StepQpKernel::warm)
      .def("warm_g_held", &StepQpKernel::warm_g_held);
  py::class_<MethodStep, std::shared_ptr<MethodStep>>(mod, "MethodStep");
  py::class_<ExactStep, MethodStep, std::shared_ptr<ExactStep>>(mod, "ExactStep")
      .def(py::init<std::shared_ptr<State>, py::object, bool, double, std::vector<double>, double,
                    py::object>());
  py::class_<QpStep, MethodStep, std::shared_ptr<QpStep>>(mod, "QpStep")
      .def(py::init<std::shared_ptr<State>, py::object, py::object, py::object, std::vector<Index>,
                    std::vector<Index>, py::handle, std::vector<double>, double, bool, py::object,
                    py::object, py::list, py::object, py::tuple>());
  py::class_<DaqpSolver>(mod, "DaqpSolver")
      .def(py::init<Index, Index, Index, py::object, py::object, py::object, py::object,
                    py::object, double, int>())
      .def("solve", &DaqpSolver::solve)
      .def("reset", &DaqpSolver::drop)
      .def_property_readonly("multipliers", &DaqpSolver::multipliers);
  py::class_<ControlStep>(mod, "ControlStep")
      .def(py::init<std::shared_ptr<State>, std::shared_ptr<MethodStep>, double, double,
                    std::vector<Index>, std::vector<Index>, py::handle, py::handle, Index>())
      .def("run", &ControlStep::run);
  py::class_<PlanLoop>(mod, "PlanLoop")
      .def(py::init<std::shared_ptr<State>, std::shared_ptr<MethodStep>, py::object, double, double,
                    std::vector<Index>, bool, py::handle, py::handle, py::handle, Index>())
      .def("run", &PlanLoop::run)
      .def_readonly("q_next", &PlanLoop::q_next)
      .def_readonly("x_next", &PlanLoop::x_next);
  mod.def("integrate_free_flyer", &integrate_free_flyer, py::arg("q"), py::arg("v"), py::arg("dt"),
          py::arg("R_root") = py::none());
}
