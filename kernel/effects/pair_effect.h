// What a pair effect may add to the contact law (kernel/contact_law.h), as
// compile-time hooks. A pair effect is a struct deriving from
// PairEffectHooks with
//   - `Params`: its coefficients for one group pair, neutral when
//     value-initialised (PairParams holds one per effect: Coeffs<E>(pp));
//   - `static bool Active(const Params&)`: whether it acts on this pair;
//   - the hooks it implements, each announced by its flag (the law calls a
//     hook only when the flag is set, so an effect without it costs nothing).
// The hooks, where the law calls them and what they return:
//   kReach          Reach(p, ri, rj): the effect acts on pairs this far
//                   apart beyond touching [m] (the pair loop keeps them);
//                   PairTension(p, b, overlap): attraction along the normal,
//                   towards j [N], on every pair in reach;
//                   PairPotential(p, ri, rj, overlap): its potential [J]
//   kContactTension ContactTension<kEnergy>(p, mo, b, kn, dt, e): a force
//                   along the normal of a touching pair [N], tension
//                   positive, booking what it dissipates in *e
//   kContactMoment  ContactMoment<kEnergy>(p, g, mo, b, ks, fn, dt, hist, m, e):
//                   adds a moment on i to m, with its history `hist`
//                   (ContactState::mr), only in pair loops compiled with
//                   moments; HistoryEnergy(p, ri, rj, ks, hist): the energy
//                   that history stores [J]; TimestepBending(p, ri, rj, ks):
//                   its rotational stiffness for the critical time step
//   kBondStrength   ScaleBondStrength(p, b, strength): the bond's strength
//                   for this pair
// Adding one: its file under kernel/effects/ and one row in effect_list.h
// (docs/adding_an_effect.md).
#pragma once
#include <tuple>
#include <type_traits>

namespace demcal {

struct PairEffectHooks {
  static constexpr bool kReach = false;
  static constexpr bool kContactTension = false;
  static constexpr bool kContactMoment = false;
  static constexpr bool kBondStrength = false;
};

// A list of effect types (the registry's, in effect_list.h).
template <class... E>
struct EffectList {};

// The pair effects of a list, as a tuple of (empty) effect objects.
template <class L>
struct PairEffectsOf;
template <class... E>
struct PairEffectsOf<EffectList<E...>> {
  using type = decltype(std::tuple_cat(
      std::conditional_t<std::is_base_of_v<PairEffectHooks, E>, std::tuple<E>, std::tuple<>>{}...));
};

// The coefficients of every effect of a tuple, one Params each.
template <class T>
struct PairEffectParamsOf;
template <class... E>
struct PairEffectParamsOf<std::tuple<E...>> {
  using type = std::tuple<typename E::Params...>;
};

}  // namespace demcal
