// Rigid-body dynamics of uneven's planar chain, specialised for speed.
//
// Same model as uneven.dynamics.build_pinocchio_model (the reference):
// q = [x_f, phi, theta_1..theta_n]; x_f slides along +x, every other
// coordinate turns a link counter-clockwise in the x-z plane (about -y);
// link i has its x axis along the link, its CoM at (com_i, com_normal_i) and the
// next joint at (length_i, 0). Gravity is -9.81 m/s^2 along z.
//
// All terms are the textbook planar ones: the CoM velocity of link i is
// J_i v with columns (1, 0) for x_f and perp(g_i - p_{j-1}) for angle
// coordinate j (p_{j-1}: the point it turns about), so that
//   H    = sum_i m_i J_i^T J_i + I_i e_i e_i^T        (CRBA)
//   nle  = sum_i m_i J_i^T (Jdot_i v + [0, g])        (RNEA with zero acceleration)
// tests/test_compiled_kernel.py checks them against Pinocchio to 1e-12.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

namespace uneven {

constexpr int MAX_NV = 24;  // x_f, phi and up to 22 joints
constexpr int XF = 0;
constexpr int PHI = 1;
constexpr int NB = 2;
constexpr double GRAVITY = 9.81;

using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MAX_NV, 1>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MAX_NV, MAX_NV>;
using Mat2N = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, MAX_NV>;

struct Link {
  double mass;              // [kg] (0 for a massless foot)
  double length;            // [m]
  double com;               // [m] from the proximal end, along the link
  double inertia;           // [kg m^2] about the CoM, out of plane
  double com_normal = 0.0;  // [m] from the proximal end, along the link's counter-clockwise normal
};

// Kinematic quantities of one evaluation (link i = 0..L-1, points p_0..p_L).
struct ChainKinematics {
  double c[MAX_NV], s[MAX_NV], w[MAX_NV];
  double px[MAX_NV + 1], pz[MAX_NV + 1];  // joint points; p_0 is the contact
  double gx[MAX_NV], gz[MAX_NV];          // link CoMs
  double agx[MAX_NV], agz[MAX_NV];        // CoM acceleration at zero qdd (centripetal)
  double vgx[MAX_NV], vgz[MAX_NV];        // CoM velocities
};

class PlanarChain {
 public:
  explicit PlanarChain(std::vector<Link> links, double gravity = GRAVITY)
      : links_(std::move(links)), gravity_(gravity) {
    L_ = static_cast<int>(links_.size());
    nv_ = L_ + 1;
    total_mass_ = 0.0;
    for (const Link& l : links_) total_mass_ += l.mass;
  }

  int nv() const { return nv_; }
  int n_links() const { return L_; }
  double total_mass() const { return total_mass_; }

  // Positions, velocities and centripetal accelerations of every link.
  void kinematics(const double* q, const double* v, ChainKinematics& k) const {
    double alpha = q[PHI], w = v[PHI];
    k.px[0] = q[XF];
    k.pz[0] = 0.0;
    double vpx = v[XF], vpz = 0.0, apx = 0.0, apz = 0.0;
    for (int i = 0; i < L_; ++i) {
      if (i > 0) {
        alpha += q[i + 1];
        w += v[i + 1];
      }
      const Link& l = links_[i];
      const double c = std::cos(alpha), s = std::sin(alpha), w2 = w * w;
      k.c[i] = c;
      k.s[i] = s;
      k.w[i] = w;
      const double rx = l.com * c - l.com_normal * s, rz = l.com * s + l.com_normal * c;  // joint -> CoM
      k.gx[i] = k.px[i] + rx;
      k.gz[i] = k.pz[i] + rz;
      k.vgx[i] = vpx - w * rz;
      k.vgz[i] = vpz + w * rx;
      k.agx[i] = apx - w2 * rx;
      k.agz[i] = apz - w2 * rz;
      k.px[i + 1] = k.px[i] + l.length * c;
      k.pz[i + 1] = k.pz[i] + l.length * s;
      vpx -= l.length * w * s;
      vpz += l.length * w * c;
      apx -= l.length * w2 * c;
      apz -= l.length * w2 * s;
    }
  }

  // Joint-space inertia H (nv x nv, both triangles).
  void mass_matrix(const ChainKinematics& k, Mat& H) const {
    H.resize(nv_, nv_);
    H(0, 0) = total_mass_;
    for (int j = 1; j <= L_; ++j) {
      // coordinate j turns links j-1.. about p_{j-1}
      const double ox = k.px[j - 1], oz = k.pz[j - 1];
      double fz = 0.0;
      for (int i = j - 1; i < L_; ++i) fz += links_[i].mass * (k.gz[i] - oz);
      H(0, j) = H(j, 0) = -fz;
      for (int m = j; m <= L_; ++m) {
        const double qx = k.px[m - 1], qz = k.pz[m - 1];
        double h = 0.0;
        for (int i = m - 1; i < L_; ++i) {
          const Link& l = links_[i];
          h += l.mass * ((k.gx[i] - ox) * (k.gx[i] - qx) + (k.gz[i] - oz) * (k.gz[i] - qz)) + l.inertia;
        }
        H(j, m) = H(m, j) = h;
      }
    }
  }

  // Generalized forces of the centripetal/Coriolis terms plus gravity (c + g), and gravity alone.
  void bias(const ChainKinematics& k, Vec& nle, Vec* grav) const {
    nle.resize(nv_);
    if (grav) grav->resize(nv_);
    // suffix sums over links i >= j-1: sum m a, sum m g x a (2-D cross)
    double Fx = 0.0, Fz = 0.0, T = 0.0, Gz = 0.0, Tg = 0.0;
    for (int i = L_ - 1; i >= 0; --i) {
      const double m = links_[i].mass;
      const double ax = k.agx[i], az = k.agz[i] + gravity_;
      Fx += m * ax;
      Fz += m * az;
      T += m * (k.gx[i] * az - k.gz[i] * ax);
      Gz += m * gravity_;
      Tg += m * k.gx[i] * gravity_;
      const int j = i + 1;  // the coordinate that turns link i about p_i
      nle[j] = T - (k.px[i] * Fz - k.pz[i] * Fx);
      if (grav) (*grav)[j] = Tg - k.px[i] * Gz;
    }
    nle[0] = Fx;
    if (grav) (*grav)[0] = 0.0;
  }

  // World (x, z) [m] of the point (along, normal) of link `link` (0 = foot) in that link's frame.
  void link_point(const ChainKinematics& k, int link, double along, double normal, double& x, double& z) const {
    x = k.px[link] + along * k.c[link] - normal * k.s[link];
    z = k.pz[link] + along * k.s[link] + normal * k.c[link];
  }

  // Jacobian (2 x nv) of the world (x, z) velocity of that point: column x_f is (1, 0); angle
  // coordinate j turns links j-1.. about p_{j-1}, so its column is perp(p - p_{j-1}) for j - 1 <= link.
  void link_point_jacobian(const ChainKinematics& k, int link, double along, double normal, Mat2N& J) const {
    double x, z;
    link_point(k, link, along, normal, x, z);
    J.setZero(2, nv_);
    J(0, 0) = 1.0;
    for (int j = 1; j <= link + 1; ++j) {
      J(0, j) = -(z - k.pz[j - 1]);
      J(1, j) = x - k.px[j - 1];
    }
  }

  // Adds J^T (fx, fz), the generalized force of a world force on that point, to gf (nv).
  void add_point_force(const ChainKinematics& k, int link, double along, double normal, double fx, double fz,
                       Vec& gf) const {
    double x, z;
    link_point(k, link, along, normal, x, z);
    gf[0] += fx;
    for (int j = 1; j <= link + 1; ++j) gf[j] += -(z - k.pz[j - 1]) * fx + (x - k.px[j - 1]) * fz;
  }

  // CoM (x, z) [m], its velocity [m/s] and optionally its Jacobian (2 x nv).
  void com(const ChainKinematics& k, double* c, double* vc, Mat2N* J) const {
    double sx = 0.0, sz = 0.0, svx = 0.0, svz = 0.0;
    for (int i = 0; i < L_; ++i) {
      const double m = links_[i].mass;
      sx += m * k.gx[i];
      sz += m * k.gz[i];
      svx += m * k.vgx[i];
      svz += m * k.vgz[i];
    }
    c[0] = sx / total_mass_;
    c[1] = sz / total_mass_;
    vc[0] = svx / total_mass_;
    vc[1] = svz / total_mass_;
    if (J) {
      J->resize(2, nv_);
      (*J)(0, 0) = 1.0;
      (*J)(1, 0) = 0.0;
      for (int j = 1; j <= L_; ++j) {
        double fx = 0.0, fz = 0.0;
        for (int i = j - 1; i < L_; ++i) {
          fx += links_[i].mass * (k.gx[i] - k.px[j - 1]);
          fz += links_[i].mass * (k.gz[i] - k.pz[j - 1]);
        }
        (*J)(0, j) = -fz / total_mass_;
        (*J)(1, j) = fx / total_mass_;
      }
    }
  }

 private:
  std::vector<Link> links_;
  double gravity_ = GRAVITY;  // [m/s^2] along -z
  int L_ = 0, nv_ = 0;
  double total_mass_ = 0.0;
};

// In-place Cholesky solve of the SPD system A x = b restricted to the free
// coordinates (locked rows: x = 0). Returns false if A is not positive definite.
inline bool solve_free(Mat& A, Vec& b, const bool* locked, int nv) {
  int idx[MAX_NV];
  int m = 0;
  for (int i = 0; i < nv; ++i)
    if (!locked[i]) idx[m++] = i;
  double Lm[MAX_NV][MAX_NV];
  double y[MAX_NV];
  for (int a = 0; a < m; ++a) {
    for (int bb = 0; bb <= a; ++bb) {
      double sum = A(idx[a], idx[bb]);
      for (int c = 0; c < bb; ++c) sum -= Lm[a][c] * Lm[bb][c];
      if (a == bb) {
        if (sum <= 0.0) {  // not positive definite: no accelerations (NaN on the free coordinates)
          for (int i = 0; i < nv; ++i) b[i] = locked[i] ? 0.0 : std::numeric_limits<double>::quiet_NaN();
          return false;
        }
        Lm[a][a] = std::sqrt(sum);  // a NaN pivot propagates to the free coordinates, as in ABA
      } else {
        Lm[a][bb] = sum / Lm[bb][bb];
      }
    }
  }
  for (int a = 0; a < m; ++a) {
    double sum = b[idx[a]];
    for (int c = 0; c < a; ++c) sum -= Lm[a][c] * y[c];
    y[a] = sum / Lm[a][a];
  }
  for (int a = m - 1; a >= 0; --a) {
    double sum = y[a];
    for (int c = a + 1; c < m; ++c) sum -= Lm[c][a] * y[c];
    y[a] = sum / Lm[a][a];
  }
  for (int i = 0; i < nv; ++i) b[i] = 0.0;
  for (int a = 0; a < m; ++a) b[idx[a]] = y[a];
  return true;
}

}  // namespace uneven
