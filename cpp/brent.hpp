// Brent's root finder, step for step the algorithm of scipy.optimize.brentq
// (scipy/optimize/Zeros/brentq.c), so that both engines locate an event at
// the same time from the same guard values.
#pragma once

#include <algorithm>
#include <cmath>

namespace uneven {

struct BrentResult {
  double root;
  bool converged;
};

template <class F>
BrentResult brentq(F&& f, double xa, double xb, double xtol, double rtol, int iter) {
  double xpre = xa, xcur = xb;
  double xblk = 0.0, fpre, fcur, fblk = 0.0, spre = 0.0, scur = 0.0, sbis;
  double delta, stry, dpre, dblk;
  fpre = f(xpre);
  fcur = f(xcur);
  if (fpre == 0) return {xpre, true};
  if (fcur == 0) return {xcur, true};
  if (std::signbit(fpre) == std::signbit(fcur)) return {0.0, false};
  for (int i = 0; i < iter; i++) {
    if (fpre != 0 && fcur != 0 && (std::signbit(fpre) != std::signbit(fcur))) {
      xblk = xpre;
      fblk = fpre;
      spre = scur = xcur - xpre;
    }
    if (std::fabs(fblk) < std::fabs(fcur)) {
      xpre = xcur;
      xcur = xblk;
      xblk = xpre;
      fpre = fcur;
      fcur = fblk;
      fblk = fpre;
    }
    delta = (xtol + rtol * std::fabs(xcur)) / 2;
    sbis = (xblk - xcur) / 2;
    if (fcur == 0 || std::fabs(sbis) < delta) return {xcur, true};
    if (std::fabs(spre) > delta && std::fabs(fcur) < std::fabs(fpre)) {
      if (xpre == xblk) {
        stry = -fcur * (xcur - xpre) / (fcur - fpre);  // interpolate
      } else {
        dpre = (fpre - fcur) / (xpre - xcur);  // extrapolate
        dblk = (fblk - fcur) / (xblk - xcur);
        stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
      }
      if (2 * std::fabs(stry) < std::min(std::fabs(spre), 3 * std::fabs(sbis) - delta)) {
        spre = scur;  // good short step
        scur = stry;
      } else {
        spre = sbis;
        scur = sbis;
      }
    } else {
      spre = sbis;
      scur = sbis;
    }
    xpre = xcur;
    fpre = fcur;
    if (std::fabs(scur) > delta) {
      xcur += scur;
    } else {
      xcur += (sbis > 0 ? delta : -delta);
    }
    fcur = f(xcur);
  }
  return {xcur, false};
}

}  // namespace uneven
