// Manifold next-event estimation through one refractive interface (Hanika,
// Droske, Fascione 2015, "Manifold next event estimation", for a chain of a
// single specular vertex): direct light from a point, spot or directional
// light that reaches a point inside a medium only by refraction, as inside a
// glass-bounded medium under a delta light. Next-event estimation is blocked
// there, and no sampled direction can hit a delta light.
//
// The unknown is the direction w from the medium point p: the ray along w
// (through index-matched boundaries) refracts at its first dielectric hit x
// into w_l, and the constraint is that w_l reaches the light (passes through
// a point light's position; equals a directional light's reversed
// direction). Newton iterations from the straight line toward the light
// solve it, with the 2x2 Jacobian of the constraint in w by central
// differences of traced rays (exact hits in double: spheres analytically,
// triangles on their plane, so differences of 1e-6 rad are accurate).
//
// At the solution the light arrives with the generalized geometric term of
// the same Jacobian: a point light of intensity I gives the incident
// radiance's delta weight T eta^2 I / |d A_perp / d w| (the area swept at the
// light per solid angle at p; r^2 without the interface), a directional light
// of irradiance E gives T eta^2 E / |d w_l / d w|, where T is the Fresnel
// transmittance at x, eta = n_p / n_light (radiance grows by eta^2 entering a
// denser medium), times the transmittance of both legs.
//
// Like Hanika's MNEE it finds the solution reached from the straight-line
// seed: unbiased where that solution is unique (a convex interface with no
// caustic of the refracted light inside the medium), and it misses light
// with two or more specular vertices (an internal reflection before p).
// Flat-faceted meshes refract piecewise: Newton may stop at a facet edge.
#pragma once

#include "engine/scene/medium_stack.h"

namespace haze {

/// A solved refraction path from p to a delta light.
struct ManifoldLightSample {
  Vec3 wi;     // unit direction from p toward the refraction point
  RGB weight;  // the incident radiance's delta weight at p along wi (see above)
  Vec3 x;      // the refraction point
  int iterations = 0;
};

/// Solves for the refraction path from p (medium stack `stack`) to the
/// point, spot or directional light `light`. False when there is none from
/// the straight-line seed: no dielectric first on the way, total internal
/// reflection, no convergence, or an occluded leg.
bool SampleManifoldLight(const Scene& scene, const Light& light, const Vec3& p, const MediumStack& stack,
                         ManifoldLightSample* out);

}  // namespace haze
