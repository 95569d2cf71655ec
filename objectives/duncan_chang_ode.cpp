#include "duncan_chang_ode.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace demcal {

namespace {
double Rad(double d) { return d * M_PI / 180.0; }

struct OdeData {
  const DuncanChangParameters* p;
  const std::function<double(double)>* sigma3;
};

int Rhs(sunrealtype e, N_Vector y, N_Vector ydot, void* user) {
  const auto* d = static_cast<const OdeData*>(user);
  const double q = NV_Ith_S(y, 0);
  const double s3 = (*d->sigma3)(e);
  if (!(s3 > 0)) return 1;  // recoverable: CVODE retries with a smaller step
  NV_Ith_S(ydot, 0) = d->p->TangentModulus(q, s3);
  return 0;
}

void Check(int flag, const char* what) {
  if (flag < 0) {
    std::ostringstream s;
    s << "CVODE failed in " << what << " (flag " << flag << ")";
    throw std::runtime_error(s.str());
  }
}
}  // namespace

bool DuncanChangParameters::IsValid(std::string* error) const {
  std::ostringstream s;
  if (!(k > 0))
    s << "K = " << k << " must be positive";
  else if (!(rf > 0 && rf <= 1))
    s << "R_f = " << rf << " must be in (0, 1]";
  else if (!(phi_deg >= 0 && phi_deg < 90))
    s << "phi = " << phi_deg << " deg must be in [0, 90)";
  else if (!(c_kpa >= 0))
    s << "c = " << c_kpa << " kPa must be >= 0";
  else if (!(pa_kpa > 0))
    s << "P_a must be positive";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

double DuncanChangParameters::FailureDeviator(double s3) const {
  const double sp = std::sin(Rad(phi_deg)), cp = std::cos(Rad(phi_deg));
  return (2 * c_kpa * cp + 2 * s3 * sp) / (1 - sp);
}

double DuncanChangParameters::TangentModulus(double q, double s3) const {
  const double sp = std::sin(Rad(phi_deg)), cp = std::cos(Rad(phi_deg));
  const double level = rf * (1 - sp) * q / (2 * c_kpa * cp + 2 * s3 * sp);
  const double ei = k * pa_kpa * std::pow(s3 / pa_kpa, n);
  const double m = 1 - level;
  return m * m * ei;
}

std::vector<double> IntegrateDuncanChang(const DuncanChangParameters& p,
                                         const std::function<double(double)>& sigma3,
                                         const std::vector<double>& strain, const OdeOptions& o) {
  std::string err;
  if (!p.IsValid(&err)) throw std::invalid_argument("Duncan-Chang parameters: " + err);
  for (size_t i = 0; i < strain.size(); ++i)
    if (strain[i] < 0 || (i > 0 && strain[i] <= strain[i - 1]))
      throw std::invalid_argument("strains for the Duncan-Chang ODE must be >= 0 and increasing");
  std::vector<double> q(strain.size(), 0.0);
  if (strain.empty()) return q;

  SUNContext ctx = nullptr;
  Check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
  N_Vector y = N_VNew_Serial(1, ctx);
  NV_Ith_S(y, 0) = 0.0;
  void* mem = CVodeCreate(CV_BDF, ctx);
  SUNMatrix a = SUNDenseMatrix(1, 1, ctx);
  SUNLinearSolver ls = SUNLinSol_Dense(y, a, ctx);
  OdeData data{&p, &sigma3};
  auto cleanup = [&]() {
    CVodeFree(&mem);
    SUNLinSolFree(ls);
    SUNMatDestroy(a);
    N_VDestroy(y);
    SUNContext_Free(&ctx);
  };
  try {
    Check(CVodeInit(mem, Rhs, 0.0, y), "CVodeInit");
    Check(CVodeSetUserData(mem, &data), "CVodeSetUserData");
    Check(CVodeSStolerances(mem, o.relative_tolerance, o.absolute_tolerance), "tolerances");
    Check(CVodeSetLinearSolver(mem, ls, a), "CVodeSetLinearSolver");
    Check(CVodeSetMaxNumSteps(mem, o.max_steps), "CVodeSetMaxNumSteps");
    double t = 0;
    for (size_t i = 0; i < strain.size(); ++i) {
      if (strain[i] == 0) continue;
      Check(CVode(mem, strain[i], y, &t, CV_NORMAL), "CVode");
      q[i] = NV_Ith_S(y, 0);
    }
  } catch (...) {
    cleanup();
    throw;
  }
  cleanup();
  return q;
}

}  // namespace demcal
