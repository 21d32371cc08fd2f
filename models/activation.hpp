#pragma once
// Elementwise activations of the checkpoint contract and their derivatives,
// written once for any scalar type T (double now; dual numbers for the search).
//   identity  z
//   tanh      tanh z,               d = 1 - tanh^2 z
//   sigmoid   1 / (1 + e^-z),       d = s (1 - s)
//   softplus  log(1 + e^z),         d = sigmoid z      (PyTorch beta = 1)
// softplus is evaluated as max(z, 0) + log1p(e^-|z|), exact for every z. PyTorch's
// nn.Softplus instead returns z itself when z > 20 (its `threshold`); the two differ
// by log1p(e^-z) < 2.1e-9 there, which is the documented difference to a PyTorch
// forward pass (docs/checkpoint-notes.md).
#include <cmath>
#include <optional>
#include <string>

namespace asnde {

enum class Activation { kIdentity, kTanh, kSigmoid, kSoftplus };

std::optional<Activation> parse_activation(const std::string& name);
const char* activation_name(Activation a);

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

/// activation(z) and its derivative at z.
template <class T>
void activate(Activation a, const T& z, T& value, T& derivative) {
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
      value = softplus(z);
      derivative = sigmoid(z);
      return;
  }
}

}  // namespace asnde
