# Jason (yeadon human inertia model) on the Batavus Browser, the rider's legs in the rear
# frame C and his upper body G leaning about a hinge: Moore 2012 (dissertation, "Leaning rider
# extension"), as BicycleParameters 1.5.2 ships it (parameter_dicts.mooreriderlean2012_browser_jason,
# d4 and l6 evaluated as written there). BSD licence: bike_lean_ros/data/LICENSE-BicycleParameters.txt.
parameterization: mooreriderlean2012
parameters: browserjason
rider: true
description: Jason on the Browser, upper body leaning (Moore 2012).
values:
  c9: 0.0
  d1: 0.9631492634872098
  d2: 0.4338396131640938
  d3: 0.0705000000001252
  d4: -0.6704626684911591
  g: 9.81
  ic11: 2.296859222953584
  ic22: 2.9922715238
  ic31: 0.01594448114273473
  ic33: 1.5101858377464155
  id11: 0.0904106601579
  id22: 0.152467620286
  ie11: 0.2811355367159554
  ie22: 0.246138810935
  ie31: 0.0063377219110826045
  ie33: 0.06782113764394461
  if11: 0.0883819364527
  if22: 0.149389340425
  ig11: 2.038073562525466
  ig22: 1.692108544034995
  ig31: 0.002113501449812
  ig33: 1.100753962972129
  k9: 0.0
  l1: 0.47759794513190806
  l2: -0.1680324796714025
  l3: -0.07654646159268344
  l4: -0.47166687226492093
  l5: 0.231223496809401
  l6: -0.271613547251923
  mc: 33.044
  md: 3.11
  me: 3.22
  mf: 2.02
  mg: 48.816
  rf: 0.34352982332
  rr: 0.340958858855
  v: 1.0
