#pragma once
// Elementwise activations of the checkpoint contract and their derivatives,
// written once for any scalar type T (double now; dual numbers for the search).
//   identity  z
//   tanh      tanh z,               d = 1 - tanh^2 z
//   sigmoid   1 / (1 + e^-z),       d = s (1 - s)
//   softplus  log(1 + e^(beta z)) / beta,  d = sigmoid(beta z)   (parameter beta > 0, default 1)
//   relu        max(z, 0),                   d = 1 (z > 0), 0 (z <= 0)
//   leaky_relu  z (z > 0), s z (z <= 0),     d = 1, s        (parameter s = negative_slope >= 0)
//   elu         z (z > 0), a (e^z - 1),      d = 1, a e^z    (parameter a = alpha > 0)
//   silu        z sigmoid(z),                d = s (1 + z (1 - s))
//   gelu        z Phi(z), Phi the standard normal CDF (PyTorch's exact GELU),
//               d = Phi(z) + z phi(z)
// softplus is evaluated as max(t, 0) + log1p(e^-|t|), t = beta z, exact for every
// z. PyTorch's nn.Softplus instead returns z itself when beta z > 20 (its
// `threshold`); the two differ by log1p(e^-t) / beta < 2.1e-9 / beta there, the
// documented difference to a PyTorch forward pass (docs/checkpoint-notes.md).
// At a kink (relu, leaky_relu, elu with alpha != 1, all at z = 0) a point
// evaluation takes the left derivative, as PyTorch's backward does; the verifier
// bounds every element of the generalized (Clarke) Jacobian there, so a verdict
// holds for each of them (docs/checkpoint-format.md).
#include <cmath>
#include <limits>
#include <optional>
#include <string>

namespace asnde {

// The last five are the elementwise functions of ONNX graphs (models/graph.hpp):
// never a layer's activation in a JSON network, so parse_activation does not
// know their names.
//   exp  e^z,    d = e^z
//   log  log z,  d = 1 / z          (z > 0)
//   sin  sin z,  d = cos z
//   cos  cos z,  d = -sin z
//   pow  z^p,    d = p z^(p - 1)    (the constant exponent p; z >= 0 unless p is an integer)
enum class Activation { kIdentity, kTanh, kSigmoid, kSoftplus, kRelu, kLeakyRelu, kElu, kSilu, kGelu,
                        kExp, kLog, kSin, kCos, kPow };

std::optional<Activation> parse_activation(const std::string& name);
const char* activation_name(Activation a);
/// The activation's parameter key in a layer ("beta", "negative_slope", "alpha"),
/// or null when it has none; and its default.
const char* activation_parameter_name(Activation a);
double activation_parameter_default(Activation a);
/// True for the activations of the contract's first version (tanh, sigmoid,
/// softplus with beta 1, identity); the others need asnde-checkpoint/1.1.
bool activation_in_format_1(Activation a, double parameter);

template <class T>
T sigmoid(const T& z) {
  using std::exp;
  if (z >= T(0)) return T(1) / (T(1) + exp(-z));
  const T e = exp(z);
  return e / (T(1) + e);
}

template <class T>
T softplus(const T& z) {
  using std::exp;
  using std::log1p;
  using std::abs;
  const T pos = z > T(0) ? z : T(0);
  return pos + log1p(exp(-abs(z)));
}

/// The standard normal CDF, 0.5 erfc(-z / sqrt 2) (accurate for z << 0 too).
template <class T>
T normal_cdf(const T& z) {
  using std::erfc;
  return T(0.5) * erfc(z * T(-0.70710678118654752440));
}

/// activation(z) and its derivative at z; `p` is the activation's parameter
/// (activation_parameter_name), ignored by those without one.
template <class T>
void activate(Activation a, double p, const T& z, T& value, T& derivative) {
  using std::cos;
  using std::exp;
  using std::expm1;
  using std::log;
  using std::pow;
  using std::sin;
  using std::tanh;
  switch (a) {
    case Activation::kIdentity:
      value = z;
      derivative = T(1);
      return;
    case Activation::kTanh:
      value = tanh(z);
      derivative = T(1) - value * value;
      return;
    case Activation::kSigmoid:
      value = sigmoid(z);
      derivative = value * (T(1) - value);
      return;
    case Activation::kSoftplus:
      if (p == 1) {
        value = softplus(z);
        derivative = sigmoid(z);
      } else {
        const T t = T(p) * z;
        value = softplus(t) / T(p);
        derivative = sigmoid(t);
      }
      return;
    case Activation::kRelu:
      value = z > T(0) ? z : T(0);
      derivative = T(z > T(0) ? 1.0 : 0.0);
      return;
    case Activation::kLeakyRelu:
      value = z > T(0) ? z : T(p) * z;
      derivative = T(z > T(0) ? 1.0 : p);
      return;
    case Activation::kElu:
      if (z > T(0)) {
        value = z;
        derivative = T(1);
      } else {
        value = T(p) * expm1(z);
        derivative = T(p) * exp(z);
      }
      return;
    case Activation::kSilu: {
      const T s = sigmoid(z);
      value = z * s;
      derivative = s * (T(1) + z * (T(1) - s));
      return;
    }
    case Activation::kGelu: {
      const T Phi = normal_cdf(z);
      value = z * Phi;
      derivative = Phi + z * exp(T(-0.5) * z * z) * T(0.39894228040143267794);  // 1 / sqrt(2 pi)
      return;
    }
    case Activation::kExp:
      value = exp(z);
      derivative = value;
      return;
    case Activation::kLog:
      // Undefined for z <= 0: the derivative too (1 / z would be log|z|'s).
      value = log(z);
      derivative = z > T(0) ? T(1) / z : T(std::numeric_limits<double>::quiet_NaN());
      return;
    case Activation::kSin:
      value = sin(z);
      derivative = cos(z);
      return;
    case Activation::kCos:
      value = cos(z);
      derivative = -sin(z);
      return;
    case Activation::kPow:
      value = pow(z, p);
      derivative = p == 1 ? T(1) : T(p) * pow(z, p - 1);
      return;
  }
}

}  // namespace asnde
