#include "models/activation.hpp"

namespace asnde {

std::optional<Activation> parse_activation(const std::string& name) {
  if (name == "identity") return Activation::kIdentity;
  if (name == "tanh") return Activation::kTanh;
  if (name == "sigmoid") return Activation::kSigmoid;
  if (name == "softplus") return Activation::kSoftplus;
  if (name == "relu") return Activation::kRelu;
  if (name == "leaky_relu") return Activation::kLeakyRelu;
  if (name == "elu") return Activation::kElu;
  if (name == "silu") return Activation::kSilu;
  if (name == "gelu") return Activation::kGelu;
  return std::nullopt;
}

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kIdentity: return "identity";
    case Activation::kTanh: return "tanh";
    case Activation::kSigmoid: return "sigmoid";
    case Activation::kSoftplus: return "softplus";
    case Activation::kRelu: return "relu";
    case Activation::kLeakyRelu: return "leaky_relu";
    case Activation::kElu: return "elu";
    case Activation::kSilu: return "silu";
    case Activation::kGelu: return "gelu";
    case Activation::kExp: return "exp";
    case Activation::kLog: return "log";
    case Activation::kSin: return "sin";
    case Activation::kCos: return "cos";
    case Activation::kPow: return "pow";
  }
  return "?";
}

const char* activation_parameter_name(Activation a) {
  switch (a) {
    case Activation::kSoftplus: return "beta";
    case Activation::kLeakyRelu: return "negative_slope";
    case Activation::kElu: return "alpha";
    default: return nullptr;
  }
}

double activation_parameter_default(Activation a) {
  switch (a) {
    case Activation::kSoftplus: return 1.0;
    case Activation::kLeakyRelu: return 0.01;  // PyTorch's default
    case Activation::kElu: return 1.0;
    default: return 0.0;
  }
}

bool activation_in_format_1(Activation a, double parameter) {
  switch (a) {
    case Activation::kIdentity:
    case Activation::kTanh:
    case Activation::kSigmoid:
      return true;
    case Activation::kSoftplus:
      return parameter == 1.0;
    default:
      return false;
  }
}

}  // namespace asnde
