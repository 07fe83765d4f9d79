#include "mstables/table_codec.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <string>

namespace haze {

namespace {
constexpr char kMagic[4] = {'H', 'Z', 'C', '1'};

// Orthonormal DCT-II basis: basis[k * n + i] = s_k cos(pi k (i + 1/2) / n).
std::vector<double> DctBasis(int n) {
  std::vector<double> b(size_t(n) * size_t(n));
  for (int k = 0; k < n; ++k) {
    const double s = std::sqrt((k == 0 ? 1.0 : 2.0) / n);
    for (int i = 0; i < n; ++i) b[size_t(k) * size_t(n) + size_t(i)] = s * std::cos(kPi * k * (i + 0.5) / n);
  }
  return b;
}

// Coefficient (k, l) indices in zonal order: low total frequency first.
std::vector<int> ZonalOrder(int n_cos, int n_phi) {
  std::vector<int> order(size_t(n_cos) * size_t(n_phi));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const int ka = a / n_phi, la = a % n_phi, kb = b / n_phi, lb = b % n_phi;
    const double fa = double(ka) / n_cos + double(la) / n_phi, fb = double(kb) / n_cos + double(lb) / n_phi;
    return fa < fb;
  });
  return order;
}

struct Transform {
  int n_cos, n_phi;
  std::vector<double> bc, bp;  // DCT bases along cos and phi
  std::vector<int> order;

  explicit Transform(const TableGrid& g)
      : n_cos(g.n_cos),
        n_phi(g.n_phi),
        bc(DctBasis(g.n_cos)),
        bp(DctBasis(g.n_phi)),
        order(ZonalOrder(n_cos, n_phi)) {}

  // a[k][l] = sum_i sum_j bc[k][i] f[i][j] bp[l][j]
  void Forward(const float* f, std::vector<double>& a, std::vector<double>& tmp) const {
    tmp.assign(size_t(n_cos) * size_t(n_phi), 0.0);
    for (int i = 0; i < n_cos; ++i)
      for (int l = 0; l < n_phi; ++l) {
        double s = 0;
        for (int j = 0; j < n_phi; ++j) s += double(f[i * n_phi + j]) * bp[size_t(l * n_phi + j)];
        tmp[size_t(i * n_phi + l)] = s;
      }
    a.assign(size_t(n_cos) * size_t(n_phi), 0.0);
    for (int k = 0; k < n_cos; ++k)
      for (int l = 0; l < n_phi; ++l) {
        double s = 0;
        for (int i = 0; i < n_cos; ++i) s += bc[size_t(k * n_cos + i)] * tmp[size_t(i * n_phi + l)];
        a[size_t(k * n_phi + l)] = s;
      }
  }
  // f[i][j] = sum_k sum_l bc[k][i] a[k][l] bp[l][j]
  void Inverse(const std::vector<double>& a, float* f, std::vector<double>& tmp) const {
    tmp.assign(size_t(n_cos) * size_t(n_phi), 0.0);
    for (int i = 0; i < n_cos; ++i)
      for (int l = 0; l < n_phi; ++l) {
        double s = 0;
        for (int k = 0; k < n_cos; ++k) s += bc[size_t(k * n_cos + i)] * a[size_t(k * n_phi + l)];
        tmp[size_t(i * n_phi + l)] = s;
      }
    for (int i = 0; i < n_cos; ++i)
      for (int j = 0; j < n_phi; ++j) {
        double s = 0;
        for (int l = 0; l < n_phi; ++l) s += tmp[size_t(i * n_phi + l)] * bp[size_t(l * n_phi + j)];
        f[i * n_phi + j] = float(s);
      }
  }
};

template <typename T>
void Put(std::vector<uint8_t>& out, T v) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}

class Reader {
 public:
  explicit Reader(const std::vector<uint8_t>& bytes) : bytes_(bytes) {}
  template <typename T>
  T Get() {
    if (pos_ + sizeof(T) > bytes_.size()) throw std::runtime_error("table payload: truncated");
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  bool AtEnd() const { return pos_ == bytes_.size(); }

 private:
  const std::vector<uint8_t>& bytes_;
  size_t pos_ = 0;
};
}  // namespace

EncodedTable EncodeTable(const MsTable& table, double tolerance, const std::vector<float>* cell_error) {
  const TableGrid& g = table.definition().grid;
  const Transform tf(g);
  const size_t dirs = g.num_dirs(), cells = g.num_cells();
  if (cell_error && cell_error->size() != cells) throw std::invalid_argument("EncodeTable: cell_error size");
  EncodedTable enc;
  auto& out = enc.bytes;
  for (char m : kMagic) Put<uint8_t>(out, uint8_t(m));
  for (int n : {g.n_rho, g.n_z, g.n_cos, g.n_phi}) Put<int32_t>(out, n);

  std::vector<double> a, tmp, kept;
  std::vector<int16_t> q;
  std::vector<float> decoded(dirs);
  double err2_total = 0, value2_total = 0;
  for (size_t c = 0; c < cells; ++c) {
    const float* f = &table.values()[c * dirs];
    double value2 = 0;
    for (size_t i = 0; i < dirs; ++i) value2 += double(f[i]) * double(f[i]);
    const double rms = std::sqrt(value2 / double(dirs));
    const double allowed = std::max(tolerance * rms, cell_error ? double((*cell_error)[c]) : 0.0);
    tf.Forward(f, a, tmp);
    // Parseval: the error of dropping coefficients is the energy they hold.
    std::vector<double> tail(dirs + 1, 0.0);  // tail[n]: energy of coefficients n.. in zonal order
    for (size_t n = dirs; n-- > 0;) tail[n] = tail[n + 1] + a[size_t(tf.order[n])] * a[size_t(tf.order[n])];
    const double budget = allowed * allowed * double(dirs);
    size_t count = 0;
    while (count < dirs && tail[count] > budget) ++count;
    // Quantise the kept ones; grow the set while quantisation breaks the budget.
    for (;;) {
      double max_abs = 0;
      for (size_t n = 0; n < count; ++n) max_abs = std::max(max_abs, std::abs(a[size_t(tf.order[n])]));
      const float scale = max_abs > 0 ? float(max_abs / 32767.0) : 0.0f;
      q.assign(count, 0);
      kept.assign(dirs, 0.0);
      for (size_t n = 0; n < count; ++n) {
        const double x = a[size_t(tf.order[n])];
        q[n] = scale > 0 ? int16_t(std::lround(std::clamp(x / scale, -32767.0, 32767.0))) : 0;
        kept[size_t(tf.order[n])] = double(q[n]) * double(scale);
      }
      tf.Inverse(kept, decoded.data(), tmp);
      double err2 = 0;
      for (size_t i = 0; i < dirs; ++i) err2 += (double(decoded[i]) - f[i]) * (double(decoded[i]) - f[i]);
      if (err2 <= budget || count == dirs) {
        Put<uint16_t>(out, uint16_t(count));
        Put<float>(out, scale);
        for (int16_t v : q) Put<int16_t>(out, v);
        err2_total += err2;
        value2_total += value2;
        enc.coefficients += int64_t(count);
        break;
      }
      ++count;
    }
  }
  enc.rms_relative_error = value2_total > 0 ? std::sqrt(err2_total / value2_total) : 0;
  return enc;
}

MsTable DecodeTable(const TableDefinition& def, const std::vector<uint8_t>& bytes) {
  const TableGrid& g = def.grid;
  Reader in(bytes);
  char magic[4];
  for (char& m : magic) m = char(in.Get<uint8_t>());
  if (std::memcmp(magic, kMagic, 4) != 0)
    throw std::runtime_error("table payload: not a haze table encoding");
  const int dims[4] = {g.n_rho, g.n_z, g.n_cos, g.n_phi};
  for (int d : dims) {
    const int32_t n = in.Get<int32_t>();
    if (n != d)
      throw std::runtime_error("table payload: grid " + std::to_string(n) +
                               " does not match the definition's " + std::to_string(d));
  }
  const Transform tf(g);
  const size_t dirs = g.num_dirs(), cells = g.num_cells();
  std::vector<float> values(g.size());
  std::vector<double> a, tmp;
  for (size_t c = 0; c < cells; ++c) {
    const size_t count = in.Get<uint16_t>();
    if (count > dirs) throw std::runtime_error("table payload: corrupt coefficient count");
    const float scale = in.Get<float>();
    a.assign(dirs, 0.0);
    for (size_t n = 0; n < count; ++n) a[size_t(tf.order[n])] = double(in.Get<int16_t>()) * double(scale);
    tf.Inverse(a, &values[c * dirs], tmp);
  }
  if (!in.AtEnd()) throw std::runtime_error("table payload: trailing bytes");
  return MsTable(def, std::move(values));
}

}  // namespace haze
