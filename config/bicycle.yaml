# The bicycle of Peterson & Hubbard 2008: the Meijaard et al. 2007 benchmark bicycle whose
# rear body B is split into the frame with the rider's legs (BF) and the rider's upper body
# (BR), hinged about a horizontal axis in the frame plane at height hR (Table 2 of the paper).
# SI units; benchmark axes (x forward, y right, z down); positions from the rear contact point
# in the upright state; inertias about each body's own mass centre, as matrix entries.
# Table 2 rounds the inertias to 3 decimals; the values here are the exact rule behind it:
# I_BF = 9/19 J and I_BR = 10/19 J, J = I_B - sum_i m_i (|d_i|^2 E - d_i d_i^T), d_i the
# offset of each part from B's mass centre (0.3, -0.9), so BF + BR is the benchmark's B.
# The file is also a ROS 2 params file: every node of the graph reads it.
/**:
  ros__parameters:
    # geometry [m, rad] and gravity [m/s^2]
    w: 1.02
    c: 0.08
    lam: 0.3141592653589793
    g: 9.81
    # rear wheel R [m, kg, kg m^2]
    rR: 0.3
    mR: 2.0
    IRxx: 0.0603
    IRyy: 0.12
    # rear frame with the rider's legs BF
    mBF: 34.0
    xBF: 0.345
    zBF: -0.765
    IBFxx: 3.868697368421052
    IBFyy: 4.666973684210526
    IBFzz: 1.2719605263157894
    IBFxz: 1.2999078947368419
    # rider's upper body BR and the height of its lean hinge
    mBR: 51.0
    xBR: 0.27
    zBR: -0.99
    IBRxx: 4.298552631578946
    IBRyy: 5.185526315789474
    IBRzz: 1.4132894736842103
    IBRxz: 1.4443421052631575
    hR: 0.9
    # the hinge's passive spring [N m/rad] and damper [N m s/rad] (Moore 2012's k9, c9;
    # 0: the paper's free hinge; optional in a file, 0 when absent)
    k9: 0.0
    c9: 0.0
    # front fork and handlebar H
    xH: 0.9
    zH: -0.7
    mH: 4.0
    IHxx: 0.05892
    IHyy: 0.06
    IHzz: 0.00708
    IHxz: -0.00756
    # front wheel F
    rF: 0.35
    mF: 3.0
    IFxx: 0.1405
    IFyy: 0.28
