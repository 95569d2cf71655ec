// Parses the CLI's --effect NAME:PARAM=VALUE[,PARAM=VALUE] into a request.
#pragma once
#include <string>

#include "kernel/effects/effect.h"

namespace demcal {

EffectRequest ParseEffectSpec(const std::string& spec);

}  // namespace demcal
