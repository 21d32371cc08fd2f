#include "models/network.hpp"
#include "models/network_impl.hpp"

#include "models/dual.hpp"

namespace asnde {

template void Network::forward<double>(const Vec<double>&, const Mat<double>&, Vec<double>&, Mat<double>&) const;
template Vec<double> Network::value<double>(const Vec<double>&) const;
template void Network::value_and_jacobian<double>(const Vec<double>&, Vec<double>&, Mat<double>&) const;
template Vec<double> network_input<double>(const Network&, const Vec<double>&, const Vec<double>&);

template void Network::forward<Dual>(const Vec<Dual>&, const Mat<Dual>&, Vec<Dual>&, Mat<Dual>&) const;
template Vec<Dual> Network::value<Dual>(const Vec<Dual>&) const;
template void Network::value_and_jacobian<Dual>(const Vec<Dual>&, Vec<Dual>&, Mat<Dual>&) const;
template Vec<Dual> network_input<Dual>(const Network&, const Vec<Dual>&, const Vec<Dual>&);

}  // namespace asnde
