# Units analysed by the main job (section 2 of the paper).  Lengths in any
# unit, beta in radians.
units:
  fig5:        {n: 6, a: 1, b: 2, c: 5, beta: 1.5}
  fig3a:       {n: 6, a: 1, b: 2, c: 4, beta: 1.4454684956268313}      # cos(beta) = 1/8: trapezoid, c = 4
  fig3b:       {n: 6, a: 1, b: 2, c: 2.6457513110645907, beta: 1.3806707234484300}  # c = sqrt(7) = c_fs
  fig6b_c3p1:  {n: 8, a: 1, b: 2, c: 3.1, beta: 1.5}
