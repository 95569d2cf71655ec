// What a boundary effect may add to the triaxial loading stage
// (kernel/triaxial_protocol.cpp): a radial stress the side wall's servo
// holds on top of sigma3, and the quantities it records at each curve point
// (its share of the recorded deviator among them). A boundary effect is a
// struct deriving from LoadingBoundaryHooks with
//   - `Params`: its coefficients, neutral when value-initialised
//     (PhysicsModel holds one per effect: BoundaryCoeffs<E>(model));
//   - `static bool Active(const Params&)`;
//   - `static void AddSideStress(const Params&, const LoadingBoundaryState&,
//     double& target)`: adds to the side wall's target stress [Pa];
//   - `static void Record(const Params&, const LoadingBoundaryState&,
//     CurvePoint&)`: writes what it records.
// While any boundary effect is active every one's hooks are called (an
// inactive one adds zero), in the registry's order.
#pragma once
#include <tuple>
#include <type_traits>

#include "../curve_point.h"
#include "pair_effect.h"

namespace demcal {

// The specimen's cell at the start of loading (0) and now.
struct LoadingBoundaryState {
  double r0 = 0, r = 0;  // side wall radius [m]
  double v0 = 0, v = 0;  // cell volume [m^3]
};

struct LoadingBoundaryHooks {};

// The boundary effects of a list, as a tuple of (empty) effect objects.
template <class L>
struct BoundaryEffectsOf;
template <class... E>
struct BoundaryEffectsOf<EffectList<E...>> {
  using type =
      decltype(std::tuple_cat(std::conditional_t<std::is_base_of_v<LoadingBoundaryHooks, E>,
                                                 std::tuple<E>, std::tuple<>>{}...));
};

}  // namespace demcal
