#pragma once
// The template body of Graph::forward (graph.hpp). A scalar type T needs + - *
// between its values, T(double), and three functions found by overload
// resolution at instantiation: activate(Activation, double, const T&, T&, T&)
// (models/activation.hpp for double and Dual; the verifier declares its own for
// Interval and the affine forms before including this file), and, where T's
// product with a constant has a cheaper or tighter form than T * T(c),
// graph_mul_const / graph_div_const overloads.
#include <type_traits>
#include <vector>

#include "models/graph.hpp"
#include "models/network.hpp"

namespace asnde {

template <class T>
T graph_mul_const(const T& x, double c) {
  return x * T(c);
}
template <class T>
T graph_div_const(const T& x, double c) {
  return x / T(c);
}

template <class T>
void Graph::forward(const Eigen::Matrix<T, Eigen::Dynamic, 1>& v,
                    const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>& dv, Eigen::Matrix<T, Eigen::Dynamic, 1>& y,
                    Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>& dy) const {
  using MatT = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Index p = dv.cols();
  std::vector<T> R(static_cast<std::size_t>(registers), T(0));
  MatT D = MatT::Constant(registers, p, T(0));
  // live[r]: register r depends on the inputs (a tangent worth carrying).
  std::vector<char> live(static_cast<std::size_t>(registers), 0);
  for (Eigen::Index i = 0; i < input_width; ++i) {
    R[static_cast<std::size_t>(i)] = v[i];
    D.row(i) = dv.row(i);
    live[static_cast<std::size_t>(i)] = p > 0;
  }
  for (const auto& [r, c] : constants) R[static_cast<std::size_t>(r)] = T(c);

  auto reg = [&](int r) -> const T& { return R[static_cast<std::size_t>(r)]; };
  auto is_live = [&](int r) { return live[static_cast<std::size_t>(r)] != 0; };
  for (const GraphStep& s : steps) {
    if (s.kind == GraphStep::Kind::kNetwork) {
      const Eigen::Index k = static_cast<Eigen::Index>(s.a.size());
      Eigen::Matrix<T, Eigen::Dynamic, 1> in(k);
      MatT din = MatT::Constant(k, p, T(0));
      bool any = false;
      for (Eigen::Index j = 0; j < k; ++j) {
        const int a = s.a[static_cast<std::size_t>(j)];
        in[j] = reg(a);
        if (is_live(a)) {
          din.row(j) = D.row(a);
          any = true;
        }
      }
      Eigen::Matrix<T, Eigen::Dynamic, 1> out;
      MatT dout;
      s.net->forward<T>(in, din, out, dout);
      for (int i = 0; i < s.count; ++i) {
        R[static_cast<std::size_t>(s.out + i)] = out[i];
        if (any) D.row(s.out + i) = dout.row(i);
        live[static_cast<std::size_t>(s.out + i)] = any;
      }
      continue;
    }
    for (int i = 0; i < s.count; ++i) {
      const int o = s.out + i;
      T& out = R[static_cast<std::size_t>(o)];
      switch (s.kind) {
        case GraphStep::Kind::kLinear: {
          T acc(s.bias[i]);
          bool any = false;
          for (std::size_t j = 0; j < s.a.size(); ++j) {
            const double w = s.weight(i, static_cast<Eigen::Index>(j));
            if (w == 0) continue;
            acc = acc + graph_mul_const(reg(s.a[j]), w);
            any = any || is_live(s.a[j]);
          }
          out = acc;
          if (any)
            for (Eigen::Index c = 0; c < p; ++c) {
              T d(0);
              for (std::size_t j = 0; j < s.a.size(); ++j) {
                const double w = s.weight(i, static_cast<Eigen::Index>(j));
                if (w != 0 && is_live(s.a[j])) d = d + graph_mul_const(D(s.a[j], c), w);
              }
              D(o, c) = d;
            }
          live[static_cast<std::size_t>(o)] = any;
          break;
        }
        case GraphStep::Kind::kScale: {
          const int a = s.a[static_cast<std::size_t>(i)];
          const double k = s.s[static_cast<std::size_t>(i)], t = s.t[static_cast<std::size_t>(i)];
          T y0 = s.divide ? graph_div_const(reg(a), k) : (k == 1 ? reg(a) : graph_mul_const(reg(a), k));
          out = t == 0 ? y0 : y0 + T(t);
          if (is_live(a))
            for (Eigen::Index c = 0; c < p; ++c)
              D(o, c) = s.divide ? graph_div_const(D(a, c), k) : (k == 1 ? D(a, c) : graph_mul_const(D(a, c), k));
          live[static_cast<std::size_t>(o)] = is_live(a);
          break;
        }
        case GraphStep::Kind::kAdd:
        case GraphStep::Kind::kSub: {
          const int a = s.a[static_cast<std::size_t>(i)], b = s.b[static_cast<std::size_t>(i)];
          const bool sub = s.kind == GraphStep::Kind::kSub;
          out = sub ? reg(a) - reg(b) : reg(a) + reg(b);
          const bool la = is_live(a), lb = is_live(b);
          if (la || lb)
            for (Eigen::Index c = 0; c < p; ++c) {
              if (la && lb)
                D(o, c) = sub ? D(a, c) - D(b, c) : D(a, c) + D(b, c);
              else if (la)
                D(o, c) = D(a, c);
              else
                D(o, c) = sub ? -D(b, c) : D(b, c);
            }
          live[static_cast<std::size_t>(o)] = la || lb;
          break;
        }
        case GraphStep::Kind::kMul: {
          const int a = s.a[static_cast<std::size_t>(i)], b = s.b[static_cast<std::size_t>(i)];
          const T va = reg(a), vb = reg(b);
          out = va * vb;
          const bool la = is_live(a), lb = is_live(b);
          if (la || lb)
            for (Eigen::Index c = 0; c < p; ++c) {
              if (la && lb)
                D(o, c) = D(a, c) * vb + va * D(b, c);
              else if (la)
                D(o, c) = D(a, c) * vb;
              else
                D(o, c) = va * D(b, c);
            }
          live[static_cast<std::size_t>(o)] = la || lb;
          break;
        }
        case GraphStep::Kind::kDot: {
          T acc(0);
          bool any = false;
          const std::size_t base = static_cast<std::size_t>(i) * static_cast<std::size_t>(s.len);
          for (int k = 0; k < s.len; ++k) {
            const int a = s.a[base + static_cast<std::size_t>(k)], b = s.b[base + static_cast<std::size_t>(k)];
            acc = acc + reg(a) * reg(b);
            any = any || is_live(a) || is_live(b);
          }
          out = acc;
          if (any)
            for (Eigen::Index c = 0; c < p; ++c) {
              T d(0);
              for (int k = 0; k < s.len; ++k) {
                const int a = s.a[base + static_cast<std::size_t>(k)], b = s.b[base + static_cast<std::size_t>(k)];
                if (is_live(a)) d = d + D(a, c) * reg(b);
                if (is_live(b)) d = d + reg(a) * D(b, c);
              }
              D(o, c) = d;
            }
          live[static_cast<std::size_t>(o)] = any;
          break;
        }
        case GraphStep::Kind::kUnary: {
          const int a = s.a[static_cast<std::size_t>(i)];
          T value(0), slope(0);
          activate(s.act, s.param, reg(a), value, slope);
          out = value;
          if (is_live(a))
            for (Eigen::Index c = 0; c < p; ++c) D(o, c) = slope * D(a, c);
          live[static_cast<std::size_t>(o)] = is_live(a);
          break;
        }
        case GraphStep::Kind::kNetwork:
          break;  // above
      }
    }
  }
  y.resize(static_cast<Eigen::Index>(outputs.size()));
  dy = MatT::Constant(static_cast<Eigen::Index>(outputs.size()), p, T(0));
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const int r = outputs[i];
    y[static_cast<Eigen::Index>(i)] = reg(r);
    if (is_live(r)) dy.row(static_cast<Eigen::Index>(i)) = D.row(r);
  }
}

}  // namespace asnde
