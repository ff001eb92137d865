# The paper's designs: the default catalog of the main workflow.
# Units (section 2): kind: unit with n, a, b, c, beta (radians).
# Surfaces (section 3): kind: surface, layers, surface: radius | implicit | profile.
# Energy targets (section 4): kind: energy, targets: [{h1, h2, barrier}], c_1 = 1.
defaults:
  fabrication:
    scale_mm: 5            # surfaces: one length unit = 5 mm fits an A3 sheet

designs:
  # figure 3: a = 1, b = 2, n = 6
  fig3a-bistable:      {kind: unit, n: 6, a: 1, b: 2, c: 4, beta: 1.4454684956268313}        # isosceles trapezoid, c = 4
  fig3b-flat-foldable: {kind: unit, n: 6, a: 1, b: 2, c: 2.6457513110645907, beta: 1.3806707234484300}  # c = sqrt(7) = c_fs
  # figure 5: the energy landscape of one unit
  fig5-unit:           {kind: unit, n: 6, a: 1, b: 2, c: 5, beta: 1.5}

  # figure 8: non-developable curvature programming, m = 6, n = 10
  fig8a-hyperboloid:
    kind: surface
    n: 10
    layers: 6
    surface: {radius: "3*sqrt(1 + 3*z**2/25)", z: [-5, 5]}
  fig8b-ellipsoid:
    kind: surface
    n: 10
    layers: 6
    surface: {implicit: "rho**2/36 + 3*z**2/100 - 1", rho_range: [0.5, 10], z: [-5, 5]}
  fig8c-sinusoid:
    kind: surface
    n: 10
    layers: 6
    surface: {radius: "2*sin(-0.6*z) + 4", z: [-5, 5]}

  # figure 10: developable curvature programming, m = 6, n = 10, one flat sheet each
  fig10a-hyperboloid:
    kind: surface
    n: 10
    layers: 6
    developable: true
    surface: {implicit: "(z + 6)*rho - 54", rho_range: [0.1, 50], z: [0, 12]}
  fig10b-paraboloid:
    kind: surface
    n: 10
    layers: 6
    developable: true
    surface: {implicit: "rho**2 + 6*z - 81", rho_range: [0.1, 50], z: [0, 12]}
  fig10c-cone:
    kind: surface
    n: 10
    layers: 6
    developable: true
    surface: {implicit: "2*rho + z - 18", rho_range: [0.1, 50], z: [0, 12]}

  # figure 11: one bistable layer with prescribed heights and barrier (c_1 = 1)
  fig11a-h2-0.4:   {kind: energy, n: 10, targets: [{h1: 0.8, h2: 0.4, barrier: 1.0e-3}], fabrication: {scale_mm: 40}}
  fig11b-h1-0.6:   {kind: energy, n: 10, targets: [{h1: 0.6, h2: 0.2, barrier: 1.0e-3}], fabrication: {scale_mm: 40}}
  fig11c-u-4e-3:   {kind: energy, n: 10, targets: [{h1: 0.8, h2: 0.2, barrier: 4.0e-3}], fabrication: {scale_mm: 40}}
  fig11d-n-6:      {kind: energy, n: 6, targets: [{h1: 0.6, h2: 0.2, barrier: 1.0e-4}], fabrication: {scale_mm: 40}}

  # figure 12: multistable tessellations collapsing in order of barrier
  fig12a-bilayer:
    kind: energy
    n: 10
    targets: [{h1: 0.6, h2: 0, barrier: 1.0e-4}, {h1: 0.4, h2: 0, barrier: 5.0e-4}]
    fabrication: {scale_mm: 40}
  fig12b-trilayer:         # the caption gives no n; at n = 10 layer 1 is out of reach (see the next entry)
    kind: energy
    n: 8
    targets: [{h1: 0.8, h2: 0, barrier: 6.0e-4}, {h1: 0.6, h2: 0, barrier: 1.0e-3}, {h1: 0.4, h2: 0, barrier: 2.0e-3}]
    fabrication: {scale_mm: 40}
  fig12b-trilayer-n10:     # kept to show an infeasible design in the summary: barrier 6e-4 < 6.054e-4 reachable
    kind: energy
    n: 10
    targets: [{h1: 0.8, h2: 0, barrier: 6.0e-4}, {h1: 0.6, h2: 0, barrier: 1.0e-3}, {h1: 0.4, h2: 0, barrier: 2.0e-3}]
    fabrication: {scale_mm: 40}
