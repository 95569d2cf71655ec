add_library(demcal_kernel
  particle_data.cpp
  micro_parameters.cpp
  neighbor_list.cpp
  servo_wall.cpp
  dem_system.cpp
  pair_lanes.cpp
  pair_lanes_avx2.cpp
  specimen.cpp
  triaxial_protocol.cpp
  geogrid.cpp
  tensile_protocol.cpp
  measuring_sphere.cpp
  stop_request.cpp
  effects/effect_registry.cpp
  effects/rolling_resistance.cpp
  effects/platen_friction.cpp
  effects/grid_interface_adhesion.cpp
  effects/membrane_restraint.cpp
  effects/undrained_pore_pressure.cpp
  effects/bond_strength_scatter.cpp
  effects/viscous_damping.cpp
  effects/suction_cohesion.cpp
  effects/grid_interface_suction.cpp
)
demcal_include_root(demcal_kernel kernel)
# AVX2 for this file only (chosen at run time); no -mfma, so no contraction.
set_source_files_properties(pair_lanes_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
target_link_libraries(demcal_kernel PUBLIC OpenMP::OpenMP_CXX)
