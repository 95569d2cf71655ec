// VTK XML PolyData (.vtp) files for ParaView: particles as points with
// radius, velocity and group; contacts as lines between particle centres
// with normal and shear force, bonded flag and kind.
#pragma once
#include <string>

#include "kernel/triaxial_protocol.h"

namespace demcal {

void WriteParticlesVtp(const std::string& path, const ParticleSnapshot& s);
void WriteContactsVtp(const std::string& path, const ParticleSnapshot& s);

}  // namespace demcal
