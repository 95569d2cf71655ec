// Where the work done on a specimen goes. With SystemOptions::track_energy
// the time step books, term by term, the work the moving walls (and any
// particle of prescribed velocity) do on the specimen and every dissipation
// of the contact law; the stored energy is read off the state. Over an
// interval without radius growth or model changes
//   boundary work = delta(kinetic + strain + suction potential) + dissipated,
// to the time integration's error: the balance tests the law's bookkeeping
// (a dissipation written wrongly, or energy the law creates, shows as a gap).
#pragma once

namespace demcal {

// Cumulative since the system was built [J].
struct EnergyLedger {
  double boundary_work = 0;    // by the walls' motion and prescribed particles
  double local_damping = 0;    // PFC's non-viscous damping
  double contact_slip = 0;     // Coulomb slip of the contacts' shear springs
  double rolling_slip = 0;     // effect rolling_resistance: rolling springs at their limit
  double dashpot = 0;          // effect viscous_damping
  double platen_slip = 0;      // effect platen_friction: the platens' shear springs
  double bond_breakage = 0;    // stored energy of bonds as they broke
  double history_dropped = 0;  // shear and rolling spring energy of contacts that opened

  double Dissipated() const {
    return local_damping + contact_slip + rolling_slip + dashpot + platen_slip + bond_breakage +
           history_dropped;
  }
  EnergyLedger& operator+=(const EnergyLedger& o) {
    boundary_work += o.boundary_work;
    local_damping += o.local_damping;
    contact_slip += o.contact_slip;
    rolling_slip += o.rolling_slip;
    dashpot += o.dashpot;
    platen_slip += o.platen_slip;
    bond_breakage += o.bond_breakage;
    history_dropped += o.history_dropped;
    return *this;
  }
  EnergyLedger operator-(const EnergyLedger& o) const {
    EnergyLedger d = *this;
    d.boundary_work -= o.boundary_work;
    d.local_damping -= o.local_damping;
    d.contact_slip -= o.contact_slip;
    d.rolling_slip -= o.rolling_slip;
    d.dashpot -= o.dashpot;
    d.platen_slip -= o.platen_slip;
    d.bond_breakage -= o.bond_breakage;
    d.history_dropped -= o.history_dropped;
    return d;
  }
};

// The energy the state holds now [J].
struct StoredEnergy {
  double kinetic = 0;        // translation and rotation (leapfrog half-step velocities)
  double pair_strain = 0;    // contact, rolling and bond springs
  double wall_strain = 0;    // ball-wall normal springs and the platens' shear springs
  double gap_potential = 0;  // of the pair effects acting across gaps, e.g. suction (<= 0)
  double Total() const { return kinetic + pair_strain + wall_strain + gap_potential; }
};

// The balance over an interval: work in, change of the stored energy, and
// what the ledger says was dissipated.
struct EnergyBalance {
  EnergyLedger ledger;  // over the interval
  StoredEnergy start, end;
  double StoredChange() const { return end.Total() - start.Total(); }
  // The part of the boundary work the books do not account for.
  double Gap() const { return ledger.boundary_work - StoredChange() - ledger.Dissipated(); }
  // Gap over the boundary work (0 when no work was done).
  double RelativeGap() const {
    return ledger.boundary_work != 0 ? Gap() / ledger.boundary_work : 0.0;
  }
};

}  // namespace demcal
