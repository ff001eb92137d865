# A small catalog: one of each kind of entry (used by the README and the tests).
# Run it: snakemake --cores 2 --config catalog=config/catalogs/example.yaml
defaults:
  fabrication: {scale_mm: 10, crease: perforated}

designs:
  unit-fig5: {kind: unit, n: 6, a: 1, b: 2, c: 5, beta: 1.5}
  vase:                                  # non-developable: one strip per layer, and a shell solid
    kind: surface
    n: 8
    layers: 3
    surface: {radius: "2 + 0.5*sin(z)", z: [0, 3]}
  cone-sheet:                            # developable: one flat sheet
    kind: surface
    n: 8
    layers: 3
    developable: true
    surface: {radius: "(9 - z)/2", z: [0, 3]}
  bistable-layer:                        # energy targets, c_1 = 1
    kind: energy
    n: 8
    targets: [{h1: 0.8, h2: 0.3, barrier: 1.0e-3}]
    fabrication: {scale_mm: 40, solid: truss}
  unreachable:                           # no design has this barrier: the summary says why
    kind: energy
    n: 10
    targets: [{h1: 0.8, h2: 0, barrier: 1.0e-5}]
