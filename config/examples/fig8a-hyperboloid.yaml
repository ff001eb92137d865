# Figure 8(a) of the paper: a hyperboloid approximated by 6 non-developable layers of 10 cells.
name: fig8a-hyperboloid
kind: surface
n: 10
layers: 6
developable: false
surface:
  radius: "3*sqrt(1 + 3*z**2/25)"
  z: [-5, 5]
fabrication:
  scale_mm: 5          # one length unit of the design = 5 mm
  crease: perforated   # or line (for scoring)
  solid: shell         # shell | hinged | truss | none
