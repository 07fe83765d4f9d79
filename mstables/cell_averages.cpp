#include "mstables/cell_averages.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace haze {

namespace {

// Volume density in the grid coordinate c in [0, n].
double Weight(double c, int n, bool rho) { return rho ? c * c * c : std::abs(2 * c / n - 1); }

// 4-point Gauss-Legendre on [a, b]: exact for the polynomials of degree 7,
// and each half-cell's integrand (a hat times the weight) is one of degree
// <= 4.
template <typename F>
double Integrate(double a, double b, const F& f) {
  static constexpr std::array<double, 4> x = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                              0.8611363115940526};
  static constexpr std::array<double, 4> w = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                              0.3478548451374538};
  double s = 0;
  for (size_t k = 0; k < 4; ++k) s += w[k] * f(0.5 * (a + b) + 0.5 * (b - a) * x[k]);
  return 0.5 * (b - a) * s;
}

// Row `i` of the forward operator: the weights of nodes i-1, i, i+1 in the
// interpolant's average over cell i. Nodes sit at j + 1/2; the interpolant
// is constant beyond the outer nodes.
std::array<double, 3> Row(int i, int n, bool rho) {
  auto weight = [&](double c) { return Weight(c, n, rho); };
  // By halves, as the hats: the z weight's kink (c = n/2) is a cell
  // boundary for even n and a cell's middle for odd n.
  const double total = Integrate(i, i + 0.5, weight) + Integrate(i + 0.5, i + 1, weight);
  std::array<double, 3> row = {0, 0, 0};
  if (!(total > 0)) {  // a degenerate cell (none for n >= 2): identity
    row[1] = 1;
    return row;
  }
  // Left half [i, i + 1/2]: between nodes i - 1 and i (t from 1/2 to 1).
  if (i == 0) {
    row[1] += Integrate(i, i + 0.5, weight);
  } else {
    row[0] += Integrate(i, i + 0.5, [&](double c) { return (1 - (c - (i - 0.5))) * weight(c); });
    row[1] += Integrate(i, i + 0.5, [&](double c) { return (c - (i - 0.5)) * weight(c); });
  }
  // Right half [i + 1/2, i + 1]: between nodes i and i + 1 (t from 0 to 1/2).
  if (i == n - 1) {
    row[1] += Integrate(i + 0.5, i + 1, weight);
  } else {
    row[1] += Integrate(i + 0.5, i + 1, [&](double c) { return (1 - (c - (i + 0.5))) * weight(c); });
    row[2] += Integrate(i + 0.5, i + 1, [&](double c) { return (c - (i + 0.5)) * weight(c); });
  }
  for (double& r : row) r /= total;
  return row;
}

// Thomas' algorithm, factored once per axis: solves A x = d for the
// tridiagonal A of Row(), in place on a strided line of `values`.
class TridiagonalSolver {
 public:
  TridiagonalSolver(int n, bool rho) : n_(n), c_(size_t(n)), inv_(size_t(n)), a_(size_t(n)) {
    double c_prev = 0;
    for (int i = 0; i < n; ++i) {
      const std::array<double, 3> r = Row(i, n, rho);
      a_[size_t(i)] = r[0];
      const double denom = r[1] - r[0] * c_prev;
      if (!(std::abs(denom) > 1e-12)) throw std::logic_error("CellAveragesToNodes: singular system");
      inv_[size_t(i)] = 1 / denom;
      c_[size_t(i)] = r[2] * inv_[size_t(i)];
      c_prev = c_[size_t(i)];
    }
  }
  // The inverse operator's squared entries, [i][j] = (A^-1)_ij^2.
  std::vector<double> SquaredInverse() const {
    std::vector<double> m(static_cast<size_t>(n_) * static_cast<size_t>(n_));
    std::vector<float> unit(static_cast<size_t>(n_));
    std::vector<double> scratch;
    for (int j = 0; j < n_; ++j) {
      std::fill(unit.begin(), unit.end(), 0.0f);
      unit[size_t(j)] = 1;
      Solve(unit.data(), 1, scratch);
      for (int i = 0; i < n_; ++i)
        m[size_t(i) * size_t(n_) + size_t(j)] = scratch[size_t(i)] * scratch[size_t(i)];
    }
    return m;
  }

  void Solve(float* values, size_t stride, std::vector<double>& scratch) const {
    scratch.resize(size_t(n_));
    double prev = 0;
    for (int i = 0; i < n_; ++i) {
      prev = (double(values[size_t(i) * stride]) - a_[size_t(i)] * prev) * inv_[size_t(i)];
      scratch[size_t(i)] = prev;
    }
    for (int i = n_ - 2; i >= 0; --i) scratch[size_t(i)] -= c_[size_t(i)] * scratch[size_t(i) + 1];
    for (int i = 0; i < n_; ++i) values[size_t(i) * stride] = float(scratch[size_t(i)]);
  }

 private:
  int n_;
  std::vector<double> c_, inv_, a_;
};

}  // namespace

void PropagateCellVariances(const TableGrid& g, std::vector<double>& variance) {
  if (variance.size() != g.num_cells()) throw std::invalid_argument("PropagateCellVariances: size mismatch");
  const std::vector<double> mr = TridiagonalSolver(g.n_rho, true).SquaredInverse();
  const std::vector<double> mz = TridiagonalSolver(g.n_z, false).SquaredInverse();
  const size_t nr = size_t(g.n_rho), nz = size_t(g.n_z);
  std::vector<double> along_rho(variance.size(), 0.0);
  for (size_t i = 0; i < nr; ++i)
    for (size_t j = 0; j < nr; ++j)
      for (size_t k = 0; k < nz; ++k) along_rho[i * nz + k] += mr[i * nr + j] * variance[j * nz + k];
  std::fill(variance.begin(), variance.end(), 0.0);
  for (size_t i = 0; i < nr; ++i)
    for (size_t k = 0; k < nz; ++k)
      for (size_t l = 0; l < nz; ++l) variance[i * nz + k] += mz[k * nz + l] * along_rho[i * nz + l];
}

double InterpolantCellAverage(const std::vector<double>& nodes, int cell, bool rho) {
  const int n = int(nodes.size());
  const std::array<double, 3> r = Row(cell, n, rho);
  double s = r[1] * nodes[size_t(cell)];
  if (cell > 0) s += r[0] * nodes[size_t(cell - 1)];
  if (cell + 1 < n) s += r[2] * nodes[size_t(cell + 1)];
  return s;
}

void CellAveragesToNodes(const TableGrid& g, std::vector<float>& values) {
  if (values.size() != g.size()) throw std::invalid_argument("CellAveragesToNodes: size mismatch");
  const TridiagonalSolver along_rho(g.n_rho, true), along_z(g.n_z, false);
  const size_t dirs = g.num_dirs();
  // rho lines: fixed (z, direction), stride n_z * dirs.
  tbb::parallel_for(0, g.n_z, [&](int iz) {
    std::vector<double> scratch;
    for (size_t d = 0; d < dirs; ++d)
      along_rho.Solve(&values[g.Index(0, iz, 0, 0) + d], size_t(g.n_z) * dirs, scratch);
  });
  // z lines: fixed (rho, direction), stride dirs.
  tbb::parallel_for(0, g.n_rho, [&](int ir) {
    std::vector<double> scratch;
    for (size_t d = 0; d < dirs; ++d) along_z.Solve(&values[g.Index(ir, 0, 0, 0) + d], dirs, scratch);
  });
}

}  // namespace haze
