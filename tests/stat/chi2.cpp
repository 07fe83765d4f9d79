#include "tests/stat/chi2.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace haze::stat {

namespace {

constexpr double kTwoPi = 2.0 * kPi;
constexpr double kGammaEps = 1e-15;
constexpr int kGammaMaxIter = 100000;  // series/fraction need O(sqrt(a)) terms: ample for any dof

// exp(-x) x^a / Gamma(a), the common prefactor, in logs to survive large a.
double GammaPrefactor(double a, double x) { return std::exp(-x + a * std::log(x) - std::lgamma(a)); }

// P(a, x) by its power series; converges quickly for x < a + 1.
double GammaPSeries(double a, double x) {
  double ap = a, term = 1.0 / a, sum = term;
  for (int n = 0; n < kGammaMaxIter; ++n) {
    ap += 1.0;
    term *= x / ap;
    sum += term;
    if (std::abs(term) < std::abs(sum) * kGammaEps) break;
  }
  return sum * GammaPrefactor(a, x);
}

// Q(a, x) by its continued fraction (modified Lentz); converges for x > a + 1
// and keeps full relative precision when Q is tiny, which 1 - P would not.
double GammaQContinuedFraction(double a, double x) {
  constexpr double kTiny = std::numeric_limits<double>::min() / kGammaEps;
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < kGammaMaxIter; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kGammaEps) break;
  }
  return GammaPrefactor(a, x) * h;
}

double SimpsonRecurse(const std::function<double(double)>& f, double a, double b, double fa, double fm,
                      double fb, double whole, double eps, int depth, int max_depth, int64_t* budget) {
  const double m = 0.5 * (a + b);
  const double lm = 0.5 * (a + m), rm = 0.5 * (m + b);
  const double flm = f(lm), frm = f(rm);
  *budget -= 2;
  const double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
  const double right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
  const double delta = left + right - whole;
  // 15 = 2^4 - 1: Simpson's error ratio between one and two panels.
  if (depth >= max_depth || *budget <= 0 || !std::isfinite(delta) || std::abs(delta) <= 15.0 * eps) {
    return left + right + delta / 15.0;
  }
  return SimpsonRecurse(f, a, m, fa, flm, fm, left, 0.5 * eps, depth + 1, max_depth, budget) +
         SimpsonRecurse(f, m, b, fm, frm, fb, right, 0.5 * eps, depth + 1, max_depth, budget);
}

// Wraps a pdf so that negative or non-finite values are counted (and read as
// 0, keeping the quadrature sane) instead of poisoning the expected counts.
template <typename Arg>
struct CheckedPdf {
  const std::function<double(Arg)>& pdf;
  uint64_t bad = 0;
  double operator()(Arg x) {
    const double v = pdf(x);
    if (std::isfinite(v) && v >= 0) return v;
    ++bad;
    return 0.0;
  }
};

void ReportBadPdf(uint64_t bad, int64_t budget_left, Chi2Result* r) {
  if (bad > 0) {
    r->passed = false;
    r->report += "FAIL: the pdf returned " + std::to_string(bad) + " negative or non-finite values\n";
  }
  if (budget_left <= 0) {
    r->passed = false;
    r->report += "FAIL: quadrature budget exhausted: the pdf is too rough to integrate (or not integrable)\n";
  }
}

std::string Format(const char* fmt, double a, double b, double c = 0, double d = 0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c, d);
  return buf;
}

// Index of the cell [edges[k], edges[k+1]) holding v; the last cell is closed.
int EdgeIndex(const std::vector<double>& edges, double v) {
  const auto it = std::upper_bound(edges.begin(), edges.end(), v);
  const int k = int(it - edges.begin()) - 1;
  return std::clamp(k, 0, int(edges.size()) - 2);
}

void CheckEdges(const std::vector<double>& edges, const char* what) {
  if (edges.size() < 2 || !std::is_sorted(edges.begin(), edges.end())) {
    throw std::invalid_argument(std::string(what) + ": need >= 2 ascending edges");
  }
}

// Adds the normalisation verdict to a finished result.
void CheckIntegral(double integral, const Chi2Options& opt, Chi2Result* r) {
  r->pdf_integral = integral;
  char buf[160];
  std::snprintf(buf, sizeof(buf), ", pdf integral = %.7f", integral);
  // The summary line ends with '\n'; keep the integral on it.
  const size_t eol = r->report.find('\n');
  r->report.insert(eol == std::string::npos ? r->report.size() : eol, buf);
  if (!(std::abs(integral - 1.0) <= opt.integral_tolerance)) {
    r->passed = false;
    std::snprintf(buf, sizeof(buf), "FAIL: pdf integrates to %.7f over the domain, not 1 (tolerance %g)\n",
                  integral, opt.integral_tolerance);
    r->report += buf;
  }
}

}  // namespace

uint64_t SeedOffset() {
  static const uint64_t offset = [] {
    const char* env = std::getenv("HAZE_CHI2_SEED_OFFSET");
    return env != nullptr ? std::strtoull(env, nullptr, 10) : 0ull;
  }();
  return offset;
}

double RegularizedGammaP(double a, double x) {
  if (!(a > 0) || !(x >= 0)) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return 0;
  return x < a + 1.0 ? GammaPSeries(a, x) : 1.0 - GammaQContinuedFraction(a, x);
}

double RegularizedGammaQ(double a, double x) {
  if (!(a > 0) || !(x >= 0)) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return 1;
  if (std::isinf(x)) return 0;
  return x < a + 1.0 ? 1.0 - GammaPSeries(a, x) : GammaQContinuedFraction(a, x);
}

double Chi2Survival(double statistic, int dof) {
  if (dof <= 0) return statistic > 0 ? 0.0 : 1.0;
  return RegularizedGammaQ(0.5 * dof, 0.5 * std::max(0.0, statistic));
}

double SidakAlpha(int num_tests, double alpha) {
  // 1 - (1 - alpha)^(1/n) without cancellation for small alpha.
  return -std::expm1(std::log1p(-alpha) / std::max(1, num_tests));
}

double AdaptiveSimpson(const std::function<double(double)>& f, double a, double b, double eps, int min_depth,
                       int max_depth, int64_t* budget) {
  int64_t local_budget = std::numeric_limits<int64_t>::max();
  if (budget == nullptr) budget = &local_budget;
  if (a == b) return 0;
  const int panels = 1 << std::max(0, min_depth);
  const double h = (b - a) / panels;
  double sum = 0, x0 = a, f0 = f(a);
  for (int i = 0; i < panels; ++i) {
    const double x1 = i + 1 == panels ? b : a + (i + 1) * h;
    const double xm = 0.5 * (x0 + x1);
    const double fm = f(xm), f1 = f(x1);
    const double whole = (x1 - x0) / 6.0 * (f0 + 4.0 * fm + f1);
    sum += SimpsonRecurse(f, x0, x1, f0, fm, f1, whole, eps / panels, 0, max_depth, budget);
    *budget -= 2;
    x0 = x1;
    f0 = f1;
  }
  return sum;
}

std::vector<double> UniformEdges(double lo, double hi, int n) {
  std::vector<double> edges(size_t(n) + 1);
  for (int i = 0; i <= n; ++i) edges[size_t(i)] = lo + (hi - lo) * i / n;
  edges.front() = lo;  // exact ends: samples at the boundary must not fall outside
  edges.back() = hi;
  return edges;
}

Chi2Result Chi2FromCounts(const std::vector<double>& observed, const std::vector<double>& expected,
                          const std::function<std::string(size_t)>& label, const Chi2Options& opt) {
  if (observed.size() != expected.size()) throw std::invalid_argument("Chi2FromCounts: size mismatch");
  const size_t n = observed.size();
  Chi2Result r;
  r.alpha = opt.alpha;

  // Samples where none can be are a failure regardless of the statistic.
  double impossible = 0;
  for (size_t i = 0; i < n; ++i) {
    if (expected[i] <= 0 && observed[i] > 0) impossible += observed[i];
  }

  // Pool the smallest cells until the pool itself expects min_expected
  // (Mitsuba's rule): the chi-square law is only good for large counts.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return expected[a] < expected[b]; });
  double pool_obs = 0, pool_exp = 0, stat = 0;
  int pool_cells = 0, cells = 0;
  for (size_t i : order) {
    if (expected[i] <= 0) continue;  // empty ones add nothing; occupied ones are counted above
    if (expected[i] < opt.min_expected || (pool_cells > 0 && pool_exp < opt.min_expected)) {
      pool_obs += observed[i];
      pool_exp += expected[i];
      ++pool_cells;
      continue;
    }
    stat += Sqr(observed[i] - expected[i]) / expected[i];
    ++cells;
  }
  if (pool_cells > 0) {
    stat += Sqr(pool_obs - pool_exp) / pool_exp;
    ++cells;
  }
  r.statistic = stat;
  r.dof = cells - 1;
  // A single occupied cell leaves nothing to test (e.g. total internal reflection).
  r.p_value = impossible > 0 ? 0.0 : (r.dof > 0 ? Chi2Survival(stat, r.dof) : 1.0);
  r.passed = impossible == 0 && r.p_value >= opt.alpha;

  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "[chi2] %s: chi2 = %.2f, dof = %d (%d cells pooled), p = %.4g, alpha = %.3g",
                opt.name.c_str(), r.statistic, r.dof, pool_cells, r.p_value, r.alpha);
  r.report = std::string(buf) + "\n";
  if (impossible > 0) {
    std::snprintf(buf, sizeof(buf), "FAIL: %.0f samples in cells of expected count 0\n", impossible);
    r.report += buf;
  }
  if (!r.passed) {
    // Worst cells by their own contribution, before pooling, so the table
    // points at where the sampler and the pdf disagree.
    std::vector<double> score(n);
    for (size_t i = 0; i < n; ++i) {
      score[i] = expected[i] > 0 ? Sqr(observed[i] - expected[i]) / expected[i]
                                 : (observed[i] > 0 ? std::numeric_limits<double>::infinity() : 0.0);
    }
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return score[a] > score[b]; });
    r.report += "  worst cells:  observed    expected   (o-e)/sqrt(e)  cell\n";
    const size_t rows = std::min(n, size_t(std::max(0, opt.worst_cells)));
    for (size_t k = 0; k < rows; ++k) {
      const size_t i = order[k];
      if (score[i] == 0) break;
      const double z = expected[i] > 0 ? (observed[i] - expected[i]) / std::sqrt(expected[i]) : kInf;
      std::snprintf(buf, sizeof(buf), "  %12.0f %11.1f %15.2f  %s\n", observed[i], expected[i], z,
                    label(i).c_str());
      r.report += buf;
    }
  }
  return r;
}

Chi2Result SphereChi2Test(const DirectionSampler& sample, const DirectionPdf& pdf, const SphereBins& bins,
                          const Chi2Options& opt) {
  const std::vector<double>& edges = bins.cos_edges;
  CheckEdges(edges, "SphereChi2Test");
  if (edges.front() != -1.0 || edges.back() != 1.0 || bins.phi_bins < 1) {
    throw std::invalid_argument("SphereChi2Test: cos edges must span [-1, 1]");
  }
  const int nt = int(edges.size()) - 1, np = bins.phi_bins;
  const size_t invalid = size_t(nt) * size_t(np);
  std::vector<double> observed(invalid + 1, 0.0), expected(invalid + 1, 0.0);

  for (uint64_t i = 0; i < opt.samples; ++i) {
    Rng rng(opt.seed + SeedOffset(), 0, i);
    const std::optional<Vec3> w = sample(rng);
    if (!w || !IsFinite(*w) || std::abs(LengthSquared(*w) - 1.0) > 1e-9) {
      observed[invalid] += 1;
      continue;
    }
    const Vec3 local = bins.frame.ToLocal(*w);
    double phi = std::atan2(local.y, local.x);
    if (phi < 0) phi += kTwoPi;
    const int ti = EdgeIndex(edges, Clamp(local.z, -1.0, 1.0));
    const int pi = std::min(int(phi / kTwoPi * np), np - 1);
    observed[size_t(ti) * size_t(np) + size_t(pi)] += 1;
  }

  double integral = 0;
  const double dphi = kTwoPi / np;
  CheckedPdf<const Vec3&> checked{pdf};
  int64_t budget = opt.quadrature_budget;
  for (int ti = 0; ti < nt; ++ti) {
    for (int pi = 0; pi < np; ++pi) {
      const double c0 = edges[size_t(ti)], c1 = edges[size_t(ti) + 1];
      const double p0 = pi * dphi, p1 = (pi + 1) * dphi;
      const auto over_cos = [&](double phi) {
        const double cp = std::cos(phi), sp = std::sin(phi);
        const auto f = [&](double c) {
          const double s = SafeSqrt(1.0 - c * c);
          return checked(bins.frame.ToWorld({s * cp, s * sp, c}));
        };
        return AdaptiveSimpson(f, c0, c1, 0.1 * opt.quadrature_eps / (p1 - p0), 3, 30, &budget);
      };
      const double mass = AdaptiveSimpson(over_cos, p0, p1, opt.quadrature_eps, 3, 30, &budget);
      integral += mass;
      expected[size_t(ti) * size_t(np) + size_t(pi)] = mass * double(opt.samples);
    }
  }

  const auto label = [&](size_t i) {
    if (i == invalid) return std::string("invalid direction (nullopt / non-unit)");
    const size_t ti = i / size_t(np), pi = i % size_t(np);
    return Format("cos theta [%.4f, %.4f], phi [%.3f, %.3f]", edges[ti], edges[ti + 1], pi * dphi,
                  (pi + 1) * dphi);
  };
  Chi2Result r = Chi2FromCounts(observed, expected, label, opt);
  r.invalid = uint64_t(observed[invalid]);
  CheckIntegral(integral, opt, &r);
  ReportBadPdf(checked.bad, budget, &r);
  const Frame& fr = bins.frame;
  const double skew = std::max({std::abs(Dot(fr.s, fr.t)), std::abs(Dot(fr.s, fr.n)),
                                std::abs(Dot(fr.t, fr.n)), std::abs(LengthSquared(fr.s) - 1),
                                std::abs(LengthSquared(fr.t) - 1), std::abs(LengthSquared(fr.n) - 1)});
  if (!(skew < 1e-9)) {  // the cells would not tile the sphere
    r.passed = false;
    r.report += "FAIL: the binning frame is not orthonormal\n";
  }
  return r;
}

Chi2Result IntervalChi2Test(const std::function<std::optional<double>(Rng&)>& sample,
                            const std::function<double(double)>& pdf, const std::vector<double>& edges,
                            const Chi2Options& opt) {
  CheckEdges(edges, "IntervalChi2Test");
  const size_t cells = edges.size() - 1, invalid = cells;
  std::vector<double> observed(cells + 1, 0.0), expected(cells + 1, 0.0);
  for (uint64_t i = 0; i < opt.samples; ++i) {
    Rng rng(opt.seed + SeedOffset(), 0, i);
    const std::optional<double> x = sample(rng);
    if (!x || !(*x >= edges.front() && *x <= edges.back())) {
      observed[invalid] += 1;
      continue;
    }
    observed[size_t(EdgeIndex(edges, *x))] += 1;
  }
  double integral = 0;
  CheckedPdf<double> checked{pdf};
  int64_t budget = opt.quadrature_budget;
  const std::function<double(double)> f = [&](double x) { return checked(x); };
  for (size_t k = 0; k < cells; ++k) {
    const double mass = AdaptiveSimpson(f, edges[k], edges[k + 1], opt.quadrature_eps, 3, 30, &budget);
    integral += mass;
    expected[k] = mass * double(opt.samples);
  }
  const auto label = [&](size_t i) {
    if (i == invalid) return std::string("invalid / outside the interval");
    return Format("[%.6g, %.6g]", edges[i], edges[i + 1]);
  };
  Chi2Result r = Chi2FromCounts(observed, expected, label, opt);
  r.invalid = uint64_t(observed[invalid]);
  CheckIntegral(integral, opt, &r);
  ReportBadPdf(checked.bad, budget, &r);
  return r;
}

Chi2Result Grid2DChi2Test(const std::function<std::optional<Point2>(Rng&)>& sample,
                          const std::function<double(Point2)>& pdf, Point2 lo, Point2 hi, int nx, int ny,
                          const Chi2Options& opt) {
  const std::vector<double> ex = UniformEdges(lo.x, hi.x, nx), ey = UniformEdges(lo.y, hi.y, ny);
  const size_t invalid = size_t(nx) * size_t(ny);
  std::vector<double> observed(invalid + 1, 0.0), expected(invalid + 1, 0.0);
  for (uint64_t i = 0; i < opt.samples; ++i) {
    Rng rng(opt.seed + SeedOffset(), 0, i);
    const std::optional<Point2> p = sample(rng);
    if (!p || !(p->x >= lo.x && p->x <= hi.x && p->y >= lo.y && p->y <= hi.y)) {
      observed[invalid] += 1;
      continue;
    }
    observed[size_t(EdgeIndex(ey, p->y)) * size_t(nx) + size_t(EdgeIndex(ex, p->x))] += 1;
  }
  double integral = 0;
  CheckedPdf<Point2> checked{pdf};
  int64_t budget = opt.quadrature_budget;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x0 = ex[size_t(i)], x1 = ex[size_t(i) + 1], y0 = ey[size_t(j)], y1 = ey[size_t(j) + 1];
      const auto over_y = [&](double x) {
        return AdaptiveSimpson(
            [&](double y) {
              return checked({x, y});
            },
            y0, y1, 0.1 * opt.quadrature_eps / (x1 - x0), 3, 30, &budget);
      };
      const double mass = AdaptiveSimpson(over_y, x0, x1, opt.quadrature_eps, 3, 30, &budget);
      integral += mass;
      expected[size_t(j) * size_t(nx) + size_t(i)] = mass * double(opt.samples);
    }
  }
  const auto label = [&](size_t k) {
    if (k == invalid) return std::string("invalid / outside the rectangle");
    const size_t i = k % size_t(nx), j = k / size_t(nx);
    return Format("x [%.4f, %.4f], y [%.4f, %.4f]", ex[i], ex[i + 1], ey[j], ey[j + 1]);
  };
  Chi2Result r = Chi2FromCounts(observed, expected, label, opt);
  r.invalid = uint64_t(observed[invalid]);
  CheckIntegral(integral, opt, &r);
  ReportBadPdf(checked.bad, budget, &r);
  return r;
}

Chi2Result BarycentricChi2Test(const std::function<std::optional<Point2>(Rng&)>& sample, int grid,
                               const Chi2Options& opt) {
  // Cells (i, j) with i + j <= grid - 1 touch the triangle: those with
  // i + j < grid - 1 lie inside, those on the diagonal are cut in half.
  std::vector<int> index(size_t(grid) * size_t(grid), -1);
  std::vector<std::pair<int, int>> cell_ij;
  std::vector<double> expected;
  const double cell_area = 1.0 / (double(grid) * grid);
  for (int i = 0; i < grid; ++i) {
    for (int j = 0; i + j < grid; ++j) {
      index[size_t(i) * size_t(grid) + size_t(j)] = int(cell_ij.size());
      cell_ij.push_back({i, j});
      const double area = i + j < grid - 1 ? cell_area : 0.5 * cell_area;
      expected.push_back(area / 0.5 * double(opt.samples));
    }
  }
  const size_t invalid = cell_ij.size();
  expected.push_back(0.0);
  std::vector<double> observed(expected.size(), 0.0);
  constexpr double kSlack = 1e-12;  // rounding of b0 + b1 at the diagonal
  for (uint64_t s = 0; s < opt.samples; ++s) {
    Rng rng(opt.seed + SeedOffset(), 0, s);
    const std::optional<Point2> b = sample(rng);
    if (!b || !std::isfinite(b->x) || !std::isfinite(b->y) || b->x < -kSlack || b->y < -kSlack ||
        b->x + b->y > 1.0 + kSlack) {
      observed[invalid] += 1;
      continue;
    }
    int i = std::clamp(int(b->x * grid), 0, grid - 1), j = std::clamp(int(b->y * grid), 0, grid - 1);
    if (i + j > grid - 1) {  // on the diagonal up to rounding: move into the cut cell
      if (i > j) {
        i = grid - 1 - j;
      } else {
        j = grid - 1 - i;
      }
    }
    observed[size_t(index[size_t(i) * size_t(grid) + size_t(j)])] += 1;
  }
  const auto label = [&](size_t k) {
    if (k == invalid) return std::string("invalid / outside the triangle");
    const auto [i, j] = cell_ij[k];
    return Format("b0 [%.3f, %.3f], b1 [%.3f, %.3f]", double(i) / grid, double(i + 1) / grid,
                  double(j) / grid, double(j + 1) / grid);
  };
  Chi2Result r = Chi2FromCounts(observed, expected, label, opt);
  r.invalid = uint64_t(observed[invalid]);
  return r;
}

Chi2Result DiscreteChi2Test(const std::function<int(Rng&)>& sample, const std::vector<double>& probabilities,
                            const Chi2Options& opt) {
  const size_t k = probabilities.size(), invalid = k;
  std::vector<double> observed(k + 1, 0.0), expected(k + 1, 0.0);
  double total = 0;
  for (size_t i = 0; i < k; ++i) {
    expected[i] = probabilities[i] * double(opt.samples);
    total += probabilities[i];
  }
  for (uint64_t s = 0; s < opt.samples; ++s) {
    Rng rng(opt.seed + SeedOffset(), 0, s);
    const int outcome = sample(rng);
    observed[outcome >= 0 && size_t(outcome) < k ? size_t(outcome) : invalid] += 1;
  }
  const auto label = [&](size_t i) {
    return i == invalid ? std::string("invalid outcome") : "outcome " + std::to_string(i);
  };
  Chi2Result r = Chi2FromCounts(observed, expected, label, opt);
  r.invalid = uint64_t(observed[invalid]);
  CheckIntegral(total, opt, &r);
  return r;
}

}  // namespace haze::stat
