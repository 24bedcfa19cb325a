"""Environment maps: projections (lat-long, cube, mirror ball, angular, dual paraboloid, octahedral,
equal-area octahedral), conversions that integrate over each texel's solid angle, and the filters of
image-based lighting (SH9 irradiance, GGX prefiltering, the BRDF LUT). docs/envmaps.md has the
conventions; texbake.bake.probes ray-traces probes of a scene."""
