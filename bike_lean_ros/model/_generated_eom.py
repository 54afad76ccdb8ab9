# GENERATED FILE: DO NOT EDIT.
# Written by `python -m bike_lean_ros.codegen.generate_eom` (sympy 1.14.0) from the
# derivation in bike_lean_ros/codegen/generate_eom.py; run it again to regenerate, and
# `python -m bike_lean_ros.codegen.generate_eom --check` to check this file is up to date.
# flake8: noqa
"""
Generated equations of motion of the bicycle with a leaning rider (see generate_eom.py).

`build(sin, cos, tan, sqrt)` returns the functions bound to the given elementary
functions: math's for speed, cmath's for complex-step differentiation.
"""

PARAMETER_NAMES = ('w', 'c', 'lam', 'g', 'rR', 'mR', 'IRxx', 'IRyy', 'mBF', 'xBF', 'zBF', 'IBFxx', 'IBFyy', 'IBFzz', 'IBFxz', 'mBR', 'xBR', 'zBR', 'IBRxx', 'IBRyy', 'IBRzz', 'IBRxz', 'hR', 'xH', 'zH', 'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz', 'rF', 'mF', 'IFxx', 'IFyy')
COORDINATES = ('x', 'y', 'yaw', 'lean', 'pitch', 'rear_wheel_angle', 'steer', 'front_wheel_angle', 'rider_lean')
BODIES = ('R', 'BF', 'BR', 'H', 'F')
# Inertias are (xx, yy, zz, xy, yz, xz) in the yaw frame A; matrices are row-major.
CONFIGURATION_LAYOUT = (('I_R', (6, 1)), ('I_BF', (6, 1)), ('I_BR', (6, 1)), ('I_H', (6, 1)), ('I_F', (6, 1)), ('Jv_R', (3, 9)), ('Jv_BF', (3, 9)), ('Jv_BR', (3, 9)), ('Jv_H', (3, 9)), ('Jv_F', (3, 9)), ('Jw_R', (3, 9)), ('Jw_BF', (3, 9)), ('Jw_BR', (3, 9)), ('Jw_H', (3, 9)), ('Jw_F', (3, 9)), ('constraint_matrix', (5, 9)))
VELOCITY_LAYOUT = (('av_R', (3, 1)), ('av_BF', (3, 1)), ('av_BR', (3, 1)), ('av_H', (3, 1)), ('av_F', (3, 1)), ('aw_R', (3, 1)), ('aw_BF', (3, 1)), ('aw_BR', (3, 1)), ('aw_H', (3, 1)), ('aw_F', (3, 1)), ('constraint_rate', (5, 1)))


def build(sin, cos, tan, sqrt):
    """Return the generated functions bound to these elementary functions."""
    def configuration_terms(yaw, lean, pitch, steer, rider_lean, p):
        """Inertias, partial (angular) velocities and the constraint matrix, flattened."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, = p
        t0 = sin(pitch)
        t1 = t0**2
        t2 = IRxx*t1
        t3 = cos(pitch)
        t4 = IRxx*t3**2
        t5 = cos(lean)
        t6 = t5**2
        t7 = sin(lean)
        t8 = t7**2
        t9 = t5*t7
        t10 = IBFxz*t0
        t11 = IBFxx*t3 + t10
        t12 = IBFxz*t3
        t13 = IBFzz*t0 + t12
        t14 = t0*t7
        t15 = IBFxx*t14 - t12*t7
        t16 = t3*t7
        t17 = -IBFzz*t16 + t10*t7
        t18 = t3*t5
        t19 = t0*t5
        t20 = sin(rider_lean)
        t21 = t20**2
        t22 = cos(rider_lean)
        t23 = t0*t22
        t24 = IBRxx*t3 + IBRxz*t23
        t25 = IBRxz*t3 + IBRzz*t23
        t26 = t20*t7
        t27 = t22*t5 - t26*t3
        t28 = t20*t5
        t29 = t22*t7
        t30 = -t28 - t29*t3
        t31 = IBRxx*t14 + IBRxz*t30
        t32 = IBRxz*t14 + IBRzz*t30
        t33 = t28*t3 + t29
        t34 = t22*t3*t5 - t26
        t35 = IBRyy*t27
        t36 = t0*t20
        t37 = sin(steer)
        t38 = sin(lam)
        t39 = t0*t38
        t40 = cos(lam)
        t41 = -t3*t37*t40 + t37*t39
        t42 = t41**2
        t43 = t38**2
        t44 = cos(steer)
        t45 = t40**2
        t46 = t43 + t44*t45
        t47 = t38*t40
        t48 = t38*t40 - t44*t47
        t49 = t0*t48
        t50 = t3*t46 + t49
        t51 = t43*t44 + t45
        t52 = t3*t48
        t53 = t0*t51 + t52
        t54 = IHxx*t50 + IHxz*t53
        t55 = IHxz*t50 + IHzz*t53
        t56 = t3*t38
        t57 = t0*t40
        t58 = t37*t56 + t37*t57
        t59 = t44*t5 - t58*t7
        t60 = t59**2
        t61 = -t0*t46 + t52
        t62 = t37*t40*t5 - t61*t7
        t63 = t37*t5
        t64 = t3*t51 - t49
        t65 = -t38*t63 - t64*t7
        t66 = IHxx*t62 + IHxz*t65
        t67 = IHxz*t62 + IHzz*t65
        t68 = t44*t7
        t69 = t5*t58 + t68
        t70 = t69**2
        t71 = t37*t7
        t72 = t40*t71 + t5*t61
        t73 = -t38*t71 + t5*t64
        t74 = IHyy*t59
        t75 = t41*t69
        t76 = t56 + t57
        t77 = t3*t40*t44 - t39*t44
        t78 = t3*t40 - t39
        t79 = t78**2
        t80 = IFxx*t79
        t81 = -t44*t56 - t44*t57
        t82 = t37*t5 - t7*t81
        t83 = t6*t79
        t84 = t5*t81 + t71
        t85 = t84**2
        t86 = t7*t78
        t87 = IFxx*t76
        t88 = IFyy*t59
        t89 = IFxx*t82
        t90 = t5*t78
        t91 = cos(yaw)
        t92 = sin(yaw)
        t93 = rR*t7
        t94 = -t93
        t95 = -t92
        t96 = rR*t5
        t97 = t0*xBF
        t98 = rR + zBF
        t99 = -t3*t98 + t97
        t100 = t3*xBF
        t101 = t0*t8
        t102 = t18*xBF + t19*t98
        t103 = t14*t98
        t104 = hR + zBR
        t105 = t104*t3
        t106 = t104*t19
        t107 = t34*xBR
        t108 = t106 + t107
        t109 = t23*xBR
        t110 = -rR
        t111 = -hR - t110
        t112 = t111*t3
        t113 = t112*t7 + t94
        t114 = t20*xBR
        t115 = -t105 + t109
        t116 = t0*xBR
        t117 = -t104
        t118 = t30*xBR
        t119 = t1*t104
        t120 = rF + zH
        t121 = t120*t72
        t122 = -w + xH
        t123 = -t121 + t122*t73
        t124 = t122*t53
        t125 = tan(lam)
        t126 = c - rR*t125 + w
        t127 = t126*t40
        t128 = t127*t76
        t129 = t128*t7
        t130 = 1/t40
        t131 = c - rF*t125
        t132 = -rF - t110 + t126*t38*t40 - t131*t47
        t133 = t131*t40
        t134 = t133*t69
        t135 = t133*t41
        t136 = t135*t90
        t137 = -t134*t76 + t136
        t138 = t129 - t130*t132*t7*t78 + t137 + t93
        t139 = t120*t50
        t140 = t122*t53 - t139
        t141 = -t120*t37*t40 - t122*t37*t38
        t142 = t133*t76
        t143 = t130*t132
        t144 = -t128 + t143*t78
        t145 = t142*t44 + t144
        t146 = -t120*t38 + t122*t40
        t147 = t122*t65
        t148 = t133*t59
        t149 = t148*t90
        t150 = -t143*t76
        t151 = t150*t8
        t152 = t127*t90
        t153 = t150*t5
        t154 = t152 - t153
        t155 = -t126*t40*t78*t8 + t134*t86 + t149 + t151 - t154*t5
        t156 = -t144
        t157 = t156*t5 + t96
        t158 = -t135*t86 - t148*t76 + t157
        t159 = t133*t78
        t160 = -t126*t40*t7*t78 + t150*t7
        t161 = t159*t68 + t160
        t162 = t122*t73
        t163 = -t127*t5*t86 + t150*t9 + t154*t7
        t164 = t156*t7 + t93
        t165 = t137 + t164
        t166 = t44*t5
        t167 = -t152 + t153
        t168 = t159*t166 + t167
        t169 = -t135
        t170 = -t134
        t171 = -t86
        t172 = 1/sqrt(t83 + t85)
        t173 = rF*t172
        t174 = t173*t90
        t175 = t174*t77
        t176 = t173*t84
        t177 = t176*t69
        t178 = -t170 - t177
        t179 = t176*t41
        t180 = -t169 - t179
        t181 = t176*t76
        t182 = -t142 - t175 + t181
        t183 = t131*t40*t44 - t176*t44
        t184 = t173*t78
        t185 = t184*t63
        t186 = -t133 + t176
        t187 = t174*t82
        # layout: CONFIGURATION_LAYOUT
        return (
            t2 + t4,
            IRyy*t6 + t2*t8 + t4*t8,
            IRyy*t8 + t2*t6 + t4*t6,
            0,
            IRyy*t5*t7 - t2*t9 - t4*t9,
            0,
            t0*t13 + t11*t3,
            IBFyy*t6 + t14*t15 - t16*t17,
            IBFyy*t8 + t18*(IBFzz*t3*t5 - t10*t5) - t19*(-IBFxx*t19 + IBFxz*t3*t5),
            t11*t14 - t13*t16,
            IBFyy*t9 - t15*t19 + t17*t18,
            -t11*t19 + t13*t3*t5,
            IBRyy*t1*t21 + t23*t25 + t24*t3,
            IBRyy*t27**2 + t14*t31 + t30*t32,
            IBRyy*t33**2 - t19*(-IBRxx*t19 + IBRxz*t34) + t34*(-IBRxz*t19 + IBRzz*t34),
            t14*t24 + t25*t30 + t35*t36,
            -t19*t31 + t32*t34 + t33*t35,
            IBRyy*t33*t36 - t19*t24 + t25*t34,
            IHyy*t42 + t50*t54 + t53*t55,
            IHyy*t60 + t62*t66 + t65*t67,
            IHyy*t70 + t72*(IHxx*t72 + IHxz*t73) + t73*(IHxz*t72 + IHzz*t73),
            t41*t74 + t54*t62 + t55*t65,
            t66*t72 + t67*t73 + t69*t74,
            IHyy*t75 + t54*t72 + t55*t73,
            IFxx*t76**2 + IFxx*t77**2 + IFyy*t42,
            IFxx*t82**2 + IFyy*t60 + t8*t80,
            IFxx*t83 + IFxx*t85 + IFyy*t70,
            t41*t88 + t77*t89 - t86*t87,
            t69*t88 - t80*t9 + t84*t89,
            IFxx*t77*t84 + IFyy*t75 + t87*t90,
            t91,
            t92,
            t94,
            0,
            0,
            0,
            0,
            0,
            0,
            t95,
            t91,
            0,
            t96,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            t93,
            0,
            0,
            0,
            0,
            0,
            t91,
            t92,
            t3*t7*t98 - t7*t97 - t93,
            0,
            -t99,
            0,
            0,
            0,
            0,
            t95,
            t91,
            t100*t8 + t101*t98 + t102*t5,
            t5*t99 + t96,
            t103 + t16*xBF,
            0,
            0,
            0,
            0,
            0,
            0,
            -t100*t9 + t102*t7 - t103*t5,
            t7*t99 + t93,
            -t102,
            0,
            0,
            0,
            0,
            t91,
            t92,
            t105*t33 + t108*t36 - t109*t33 + t113,
            -t1*t114*t22 + t105*t36 + t115*t36,
            t104*t22*t3 + t111*t3 - t116*t21 - t116*t22**2,
            0,
            0,
            0,
            t117*t36,
            t95,
            t91,
            t0*t111*t6 + t101*t111 + t104*t14*t33 + t108*t27 - t118*t33,
            -t112*t5 + t115*t27 - t118*t36 + t119*t26 + t96,
            t0*t104*t22*t7 + t0*t111*t7 - t114*t27 - t118*t22,
            0,
            0,
            0,
            t117*t27,
            0,
            0,
            -t106*t33 - t107*t33 + t108*t33,
            -t107*t36 - t113 + t115*t33 - t119*t28,
            -t0*t104*t22*t5 - t107*t22 - t111*t19 - t114*t33,
            0,
            0,
            0,
            t117*t33,
            t91,
            t92,
            t120*t50*t69 + t123*t41 - t124*t69 - t138,
            -t124*t41 + t139*t41 + t140*t41,
            -t124*t44 + t139*t44 + t141*t41 + t145,
            0,
            -t135 + t146*t41,
            0,
            0,
            t95,
            t91,
            t120*t62*t69 + t123*t59 - t147*t69 - t155,
            t120*t41*t62 + t140*t59 - t147*t41 + t158,
            t120*t44*t62 + t141*t59 - t147*t44 - t161,
            0,
            t146*t59 - t148,
            0,
            0,
            0,
            0,
            t121*t69 + t123*t69 - t162*t69 + t163,
            t121*t41 + t140*t69 - t162*t41 + t165,
            t121*t44 + t141*t69 - t162*t44 + t168,
            0,
            -t134 + t146*t69,
            0,
            0,
            t91,
            t92,
            -t138,
            0,
            t145,
            0,
            t169,
            0,
            0,
            t95,
            t91,
            -t155,
            t158,
            -t161,
            0,
            -t148,
            0,
            0,
            0,
            0,
            t163,
            t165,
            t168,
            0,
            t170,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            t5,
            t5,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            t7,
            t7,
            0,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            t5,
            0,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            t7,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            0,
            0,
            0,
            t3,
            0,
            0,
            0,
            0,
            t5,
            0,
            0,
            0,
            t14,
            0,
            0,
            1,
            0,
            t7,
            0,
            0,
            0,
            -t19,
            0,
            0,
            0,
            1,
            0,
            0,
            t76,
            0,
            0,
            0,
            0,
            0,
            0,
            t5,
            0,
            t171,
            0,
            0,
            0,
            0,
            1,
            0,
            t7,
            0,
            t90,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            0,
            t76,
            t41,
            0,
            0,
            0,
            0,
            0,
            t5,
            0,
            t171,
            t59,
            0,
            0,
            0,
            1,
            0,
            t7,
            0,
            t90,
            t69,
            0,
            t91,
            t92,
            0,
            0,
            rR,
            rR,
            0,
            0,
            0,
            t95,
            t91,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            t91,
            t92,
            -t129 - t136 + t143*t86 + t175*t69 + t178*t76 + t94,
            t175*t41 + t180*t76 + t182*t41,
            t144 + t166*t184*t77 + t183*t76 - t185*t41,
            0,
            t186*t41,
            t175 - t181,
            0,
            t95,
            t91,
            t127*t78*t8 - t149 - t151 + t154*t5 - t178*t86 + t187*t69,
            t157 - t180*t86 + t182*t59 + t187*t41,
            rF*t172*t44*t5*t78*t82 - t160 - t183*t86 - t185*t59,
            0,
            t186*t59,
            t176*t86 + t187,
            0,
            0,
            0,
            -t134*t90 + t163 + t177*t90 + t178*t90,
            t164 + t179*t90 + t180*t90 + t182*t69,
            t166*t176*t78 + t167 + t183*t90 - t185*t69,
            0,
            t186*t69,
            0,
            0,
        )

    def velocity_terms(yaw, lean, pitch, steer, rider_lean, x_d, y_d, yaw_d, lean_d, pitch_d, rear_wheel_angle_d, steer_d, front_wheel_angle_d, rider_lean_d, p):
        """Accelerations at du/dt = 0 and d/dt(A) u, flattened."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, = p
        t0 = cos(lean)
        t1 = lean_d*yaw_d
        t2 = t0*t1
        t3 = -2*rR*t2
        t4 = sin(lean)
        t5 = t0**2
        t6 = rR*yaw_d**2
        t7 = t4*t5*t6
        t8 = t4**2
        t9 = t6*t8
        t10 = lean_d**2*rR + t9
        t11 = t10*t4
        t12 = t11 + t7
        t13 = t0*t9
        t14 = cos(pitch)
        t15 = rR + zBF
        t16 = t4*yaw_d
        t17 = pitch_d + t16
        t18 = t17**2
        t19 = sin(pitch)
        t20 = lean_d*t19
        t21 = t0*yaw_d
        t22 = t14*t21
        t23 = t20 + t22
        t24 = lean_d*t14
        t25 = t19*t21
        t26 = t24 - t25
        t27 = -t15*t26 + t23*xBF
        t28 = lean_d*t0*t15*yaw_d - t18*xBF - t23*t27
        t29 = -t15*t18 - t2*xBF + t26*t27
        t30 = t17*t23
        t31 = lean_d*t19*t4*yaw_d - pitch_d*t20 - pitch_d*t22
        t32 = t15*t30 - t15*t31 + t17*t26*xBF + xBF*(lean_d*pitch_d*t14 - pitch_d*t25 - t16*t24)
        t33 = t14*t29
        t34 = t0*t10 - t13
        t35 = -rR
        t36 = -hR - t35
        t37 = -t18*t36 - t26**2*t36
        t38 = t2*t36 + t23*t26*t36
        t39 = cos(rider_lean)
        t40 = hR + zBR
        t41 = pitch_d*t39
        t42 = sin(rider_lean)
        t43 = t20*t42
        t44 = t39*t4
        t45 = t0*t42
        t46 = t14*t45
        t47 = t44 + t46
        t48 = t41 + t43 + t47*yaw_d
        t49 = t48**2
        t50 = rider_lean_d + t26
        t51 = pitch_d*t42
        t52 = t20*t39
        t53 = t4*t42
        t54 = t0*t14*t39 - t53
        t55 = -t51 + t52 + t54*yaw_d
        t56 = -t40*t50 + t55*xBR
        t57 = t0*t19
        t58 = -rider_lean_d*t51 + rider_lean_d*t52 + t24*t51 + yaw_d*(lean_d*t0*t39 + rider_lean_d*t0*t14*t39 - rider_lean_d*t53 - t24*t53 - t51*t57)
        t59 = -t40*t49 + t50*t56 - t58*xBR
        t60 = t40*t58 - t49*xBR - t55*t56
        t61 = -t31*t40 + t40*t48*t55 + t48*t50*xBR + xBR*(-rider_lean_d*t41 - rider_lean_d*t43 + t24*t41 + yaw_d*(-lean_d*t45 - rider_lean_d*t44 - rider_lean_d*t46 - t24*t44 - t41*t57))
        t62 = t30*t36 - t31*t36
        t63 = t19*t4
        t64 = t14*t37
        t65 = -t11 - t7
        t66 = cos(lam)
        t67 = t66**2
        t68 = cos(steer)
        t69 = sin(lam)
        t70 = t69**2
        t71 = t67 + t68*t70
        t72 = t19*t71
        t73 = t66*t69
        t74 = t66*t69 - t68*t73
        t75 = t14*t74
        t76 = t72 + t75
        t77 = rF + zH
        t78 = pitch_d*t68
        t79 = sin(steer)
        t80 = t19*t69
        t81 = t14*t66
        t82 = t79*t80 - t79*t81
        t83 = lean_d*t82
        t84 = t4*t68
        t85 = t14*t69
        t86 = t19*t66
        t87 = t79*t85 + t79*t86
        t88 = t0*t87
        t89 = t84 + t88
        t90 = t78 + t83 + t89*yaw_d
        t91 = t90**2
        t92 = -w + xH
        t93 = pitch_d*t79
        t94 = steer_d*t69
        t95 = t19*t68
        t96 = steer_d*t66
        t97 = t14*t68
        t98 = t85*t93 + t86*t93 + t94*t95 - t96*t97
        t99 = t4*t79
        t100 = t4*t87
        t101 = -t80*t93 + t81*t93 + t94*t97 + t95*t96
        t102 = lean_d*t0*t68 - lean_d*t100 - steer_d*t99 + t0*t101
        t103 = lean_d*t98 - steer_d*t93 + t102*yaw_d
        t104 = t67*t68 + t70
        t105 = t104*t14
        t106 = t19*t74
        t107 = t105 + t106
        t108 = t104*t19
        t109 = -t108 + t75
        t110 = t0*t109 + t66*t99
        t111 = lean_d*t107 + t110*yaw_d + t66*t93 + t94
        t112 = t14*t71
        t113 = -t106 + t112
        t114 = t0*t113 - t69*t99
        t115 = lean_d*t76 + t114*yaw_d - t69*t93 + t96
        t116 = -t111*t77 + t115*t92
        t117 = -t103*t92 + t111*t116 - t77*t91
        t118 = t103*t77 - t115*t116 - t91*t92
        t119 = steer_d*t79
        t120 = t119*t73
        t121 = pitch_d*t75 + t120*t19
        t122 = t0*t79
        t123 = t109*t4
        t124 = pitch_d*t106
        t125 = t119*t70
        t126 = t122*t69
        t127 = t113*t4
        t128 = t111*t90*t92 + t115*t77*t90 - t77*(lean_d*(-pitch_d*t108 - t119*t14*t67 + t121) + t78*t96 + yaw_d*(lean_d*t122*t66 - lean_d*t123 + t0*(-pitch_d*t105 + steer_d*t14*t66*t69*t79 + steer_d*t19*t67*t79 - t124) + t84*t96)) + t92*(lean_d*(pitch_d*t112 + t120*t14 - t124 - t125*t19) - t78*t94 + yaw_d*(-lean_d*t126 - lean_d*t127 + t0*(-pitch_d*t72 - t121 - t125*t14) - t84*t94))
        t129 = t14*t66*t68 - t68*t80
        t130 = t85 + t86
        t131 = lean_d*t130
        t132 = t14*t66 - t80
        t133 = t131 + t132*t21
        t134 = steer_d + t133
        t135 = tan(lam)
        t136 = c - rF*t135
        t137 = t136*t66
        t138 = t134**2*t137 + t137*t91
        t139 = -pitch_d*t14*t66 + pitch_d*t80
        t140 = -t139
        t141 = lean_d*t132
        t142 = pitch_d*t85
        t143 = pitch_d*t86
        t144 = -t142 - t143
        t145 = lean_d*t140 - t141*t16 + t144*t21
        t146 = -t68*t85 - t68*t86
        t147 = t0*t146
        t148 = t147 + t99
        t149 = lean_d*t129 + t148*yaw_d + t93
        t150 = t137*t149
        t151 = -t137*t145 - t150*t90
        t152 = c - rR*t135 + w
        t153 = t152*t66
        t154 = 1/t66
        t155 = -rF - t136*t73 + t152*t66*t69 - t35
        t156 = -t130
        t157 = t141 + t156*t21
        t158 = t154*t155
        t159 = t133*t152*t66 - t157*t158
        t160 = lean_d*t0*t154*t155*yaw_d - t133*t159 - t153*t18
        t161 = -t153*t2 + t157*t159 - t158*t18
        t162 = t103*t136*t66 - t134*t150
        t163 = t129*t138 + t130*t161 + t130*t162 + t132*t160 + t151*t82 + t3
        t164 = t0*t68 - t100
        t165 = t146*t4
        t166 = t0*t79 - t165
        t167 = lean_d*t156
        t168 = t133*t158*t17 + t145*t153 + t153*t157*t17 - t158*(lean_d*t144 + t139*t21 - t16*t167)
        t169 = t132*t4
        t170 = t162*t169
        t171 = t161*t169
        t172 = t156*t160
        t173 = t172*t4
        t174 = t0*t132
        t175 = t0*t172 + t138*t148 + t151*t89 + t161*t174 + t162*t174 + t168*t4 + t34
        t176 = pitch_d*t21
        t177 = rear_wheel_angle_d*t23
        t178 = rear_wheel_angle_d*t14*t26
        t179 = lean_d*pitch_d
        t180 = t179*t4
        t181 = -lean_d*yaw_d + t180
        t182 = t0*t179
        t183 = -t176
        t184 = rider_lean_d*t17
        t185 = t14*t184
        t186 = rider_lean_d*t23
        t187 = steer_d*t157
        t188 = steer_d*t17
        t189 = t156*t188
        t190 = t0*t187 + t181 + t189*t4
        t191 = t0*t189 + t182 - t187*t4
        t192 = front_wheel_angle_d*t134
        t193 = front_wheel_angle_d*t149
        t194 = yaw_d*sin(yaw)
        t195 = t194*x_d
        t196 = cos(yaw)
        t197 = t196*yaw_d
        t198 = t197*x_d
        t199 = t194*y_d
        t200 = t132**2
        t201 = t148**2 + t200*t5
        t202 = 1/sqrt(t201)
        t203 = rF*t202
        t204 = t148*t203
        t205 = steer_d*(-t137 + t204)
        t206 = lean_d*t122
        t207 = steer_d*t84
        t208 = lean_d*t165
        t209 = t14*t79
        t210 = t19*t79*t96 + t209*t94 + t78*t80 - t78*t81
        t211 = t0*t210
        t212 = t206 + t207 - t208 + t211
        t213 = t203*t212
        t214 = t201**(-3/2)
        t215 = lean_d*t0*t200*t4 - 1/2*t132*t5*(-2*t142 - 2*t143) - 1/2*t148*(2*t206 + 2*t207 - 2*t208 + 2*t211)
        t216 = rF*t214*t215
        t217 = t148*t216
        t218 = steer_d*(t213 + t217)
        t219 = t141*t4
        t220 = t129*t203
        t221 = t219*t220
        t222 = t0*t144
        t223 = t203*t222
        t224 = t129*t223
        t225 = steer_d*t19*t69*t79 - t209*t96 - t78*t85 - t78*t86
        t226 = t174*t203
        t227 = t225*t226
        t228 = t174*t216
        t229 = t129*t228
        t230 = t130*t213 + t130*t217 + t140*t204 + t221 - t224 - t227 - t229
        t231 = t140*t153
        t232 = t144*t158
        t233 = t132*t203
        t234 = t141*t84
        t235 = t0*t68
        t236 = steer_d*t233*t235
        t237 = steer_d*t122
        t238 = t132*t237
        t239 = t122*t82
        t240 = t144*t203
        t241 = t122*t233
        t242 = t136*t66*t68 - t204*t68
        t243 = t132*t216
        t244 = rF*steer_d*t148*t202*t79 - t136*t79*t96 - t213*t68 - t217*t68
        t245 = lean_d*rR
        t246 = t0*t245
        t247 = t169*t83
        t248 = t0*t141
        t249 = t204*t89
        t250 = t136*t66*t89 - t249
        t251 = t129*t226
        t252 = t213*t89
        t253 = t102*t204
        t254 = t217*t89
        t255 = t102*t136*t66 - t252 - t253 - t254
        t256 = t204*t82
        t257 = t136*t66*t82 - t256
        t258 = rF*t130*t148*t202 - t130*t137 - t251
        t259 = t204*t98
        t260 = t213*t82
        t261 = t217*t82
        t262 = t136*t66*t98 - t259 - t260 - t261
        t263 = -t137*t140 + t230
        t264 = -lean_d*t84 - lean_d*t88 - t101*t4 - t237
        t265 = t144*t4
        t266 = t166*t203
        t267 = t219*t266
        t268 = t166*t223
        t269 = -lean_d*t147 - lean_d*t99 + steer_d*t0*t68 - t210*t4
        t270 = t226*t269
        t271 = t166*t228
        t272 = t139*t158
        t273 = t272*t4
        t274 = lean_d*t0
        t275 = t156*t158
        t276 = t122*t240
        t277 = t122*t243
        t278 = lean_d*t4
        t279 = -t0*t275 + t153*t174
        t280 = t153*t219
        t281 = t153*t222
        t282 = t0*t272
        t283 = t275*t278
        t284 = -t280 + t281 - t282 + t283
        t285 = t130*t152*t66 - t132*t158
        t286 = t231 - t232
        t287 = t137*t89
        t288 = t158*t167
        # layout: VELOCITY_LAYOUT
        return (
            t3,
            -t12,
            t0*t10 - t13,
            t14*t28 + t19*t29 + t3,
            t0*t32 - t12 + t19*t28*t4 - t33*t4,
            -t0*t19*t28 + t0*t33 + t32*t4 + t34,
            t14*t38 + t14*t60 + t19*t37 + t19*t39*t59 + t19*t42*t61 + t3,
            t0*t62 + t38*t63 - t4*t64 + t59*(-t14*t44 - t45) + t60*t63 + t61*(t0*t39 - t14*t53) + t65,
            t0*t64 + t34 - t38*t57 + t4*t62 + t47*t61 + t54*t59 - t57*t60,
            t107*t118 + t117*t76 + t128*t82 + t163,
            t0*t168 + t117*(-t126 - t127) + t118*(t0*t66*t79 - t123) + t128*t164 + t138*t166 + t151*t164 - t170 - t171 - t173 + t65,
            t110*t118 + t114*t117 + t128*t89 + t175,
            t163,
            t0*t168 - t12 + t138*t166 + t151*t164 - t170 - t171 - t173,
            t175,
            rear_wheel_angle_d*t19*t26 - t14*t177 - t176,
            -t177*t63 - t178*t4 - t181,
            t0*t178 + t177*t57 + t182,
            t183,
            -t181,
            t182,
            -t176 - t184*t19,
            t0*t186 + t1 - t180 + t185*t4,
            -t0*t185 + t182 + t186*t4,
            steer_d*t132*t17 - t176,
            -t190,
            t191,
            -t129*t192 + t130*t193 + t132*t188 + t183,
            -t166*t192 - t169*t193 - t190,
            -t148*t192 + t174*t193 + t191,
            -t195 + t196*y_d*yaw_d,
            -t198 - t199,
            -front_wheel_angle_d*t230 + lean_d*(t130*t262 + t140*t257 - t220*t247 + t224*t82 + t227*t82 + t229*t82 + t251*t98 + t258*t98 + t263*t82) + pitch_d*(t129*t132*t216*t235 + t130*t244 + t140*t242 + t144*t220*t235 - t220*t234 - t220*t238 + t225*t233*t235 - t231 + t232 + t233*t83*t99 - t236*t82 - t239*t240 - t239*t243 - t241*t98) - t195 + t197*y_d + t205*t98 + t218*t82 + yaw_d*(-t0*t131*t153 + t102*t251 + t130*t255 - t137*t174*t98 - t137*t222*t82 + t137*t247 + t140*t250 + t158*t248 - t221*t89 + t224*t89 + t227*t89 + t229*t89 - t231*t4 + t232*t4 - t246),
            front_wheel_angle_d*(t169*t213 + t169*t217 + t204*t248 + t204*t265 - t267 + t268 + t270 + t271) + lean_d*(t0*t286 + t164*t263 + t166*t226*t98 - t169*t262 - t245*t4 - t247*t266 - t248*t257 - t257*t265 + t258*t264 + t268*t82 + t270*t82 + t271*t82 - t278*t285) + pitch_d*(lean_d*rF*t132*t164*t202*t4*t79 + lean_d*t0*t132*t152*t66 + rF*t0*t132*t166*t214*t215*t68 + rF*t0*t132*t202*t269*t68 + rF*t0*t144*t166*t202*t68 + t144*t152*t4*t66 - t164*t236 - t164*t276 - t164*t277 - t166*t233*t237 - t169*t244 - t234*t266 - t241*t264 - t242*t248 - t242*t265 - t273 - t274*t275) + t164*t218 - t198 - t199 + t205*t264 + yaw_d*(2*lean_d*t0*t132*t152*t4*t66 + lean_d*t132*t136*t164*t4*t66 + rF*t0*t102*t132*t166*t202 + rF*t0*t132*t166*t214*t215*t89 + rF*t0*t132*t202*t269*t89 + rF*t0*t144*t166*t202*t89 - 2*t0*t275*t278 + t0*t284 - t137*t164*t222 - t137*t174*t264 + t144*t152*t66*t8 - t169*t255 - t248*t250 - t250*t265 - t267*t89 - t272*t8 - t278*t279),
            lean_d*(t102*t258 + t174*t259 + t174*t260 + t174*t261 + t174*t262 - t204*t247 - t219*t257 + t222*t256 + t222*t257 + t246 + t263*t89 + t274*t285 + t286*t4) + pitch_d*(lean_d*rF*t132*t202*t4*t79*t89 + rF*t0*t132*t148*t214*t215*t68 + rF*t0*t132*t202*t212*t68 + rF*t0*t144*t148*t202*t68 + t0*t132*t244 + t0*t144*t242 - t102*t241 - t204*t234 - t204*t238 - t219*t242 - t236*t89 - t276*t89 - t277*t89 + t280 - t281 + t282 - t283) + t102*t205 + t218*t89 + yaw_d*(-t0*t153*t265 + t0*t273 - t102*t137*t174 - t141*t153*t5 + t141*t153*t8 + t174*t252 + t174*t253 + t174*t254 + t174*t255 - t219*t249 - t219*t250 + t219*t287 + t222*t249 + t222*t250 - t222*t287 + t274*t279 + t284*t4 + t288*t5 - t288*t8),
        )

    def holonomic(lean, pitch, steer, p):
        """Height of the front contact point (zero on the ground) and its pitch derivative."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, = p
        t0 = cos(lean)
        t1 = sin(lam)
        t2 = cos(pitch)
        t3 = t1*t2
        t4 = sin(pitch)
        t5 = cos(lam)
        t6 = t4*t5
        t7 = -t3 - t6
        t8 = tan(lam)
        t9 = c - rR*t8 + w
        t10 = t0*t5*t9
        t11 = t1*t4
        t12 = t11 - t2*t5
        t13 = -t12
        t14 = t5*(c - rF*t8)
        t15 = t0*(-rF + rR - t1*t14 + t1*t5*t9)/t5
        t16 = t0**2
        t17 = t13**2*t16
        t18 = cos(steer)
        t19 = t0*(-t18*t3 - t18*t6) + sin(lean)*sin(steer)
        t20 = t17 + t19**2
        t21 = rF/sqrt(t20)
        t22 = -t14 + t19*t21
        t23 = t13*t16*(-2*t3 - 2*t6)
        t24 = t0*(t11*t18 - t18*t2*t5)
        t25 = rF*(-t19*t24 - 1/2*t23)/t20**(3/2)
        # height [m], d height / d pitch [m/rad]
        return (
            -rR*t0 + t10*t7 + t13*t15 + t17*t21 + t19*t22,
            t10*t12 + t15*t7 + t17*t25 + t19*(t19*t25 + t21*t24) + t21*t23 + t22*t24,
        )

    def heights(lean, pitch, steer, rider_lean, p):
        """Heights of the mass centres above the ground [m], in the order of BODIES."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, = p
        t0 = cos(lean)
        t1 = rR*t0
        t2 = sin(pitch)
        t3 = t0*t2
        t4 = cos(pitch)
        t5 = t0*t4
        t6 = -rR
        t7 = sin(lean)
        t8 = cos(lam)
        t9 = tan(lam)
        t10 = c - rR*t9 + w
        t11 = sin(lam)
        t12 = t11*t4
        t13 = t2*t8
        t14 = t0*t10*t8*(-t12 - t13)
        t15 = c - rF*t9
        t16 = t7*sin(steer)
        t17 = cos(steer)
        t18 = t0*(-t12*t17 - t13*t17) + t16
        t19 = t8**2
        t20 = t11**2
        t21 = t11*t8
        t22 = t11*t8 - t17*t21
        t23 = t0*(-t11*t2 + t4*t8)*(-rF + t10*t11*t8 - t15*t21 - t6)/t8
        # one height per body
        return (
            t1,
            t1 + t3*xBF - t5*(rR + zBF),
            t1 + t3*xBR - t5*(-hR - t6) - (hR + zBR)*(t0*t4*cos(rider_lean) - t7*sin(rider_lean)),
            rR*t0 - t14 + t15*t18*t8 - t23 - (rF + zH)*(t0*(-t2*t22 + t4*(t17*t20 + t19)) - t11*t16) - (-w + xH)*(t0*(-t2*(t17*t19 + t20) + t22*t4) + t16*t8),
            t1 - t14 + t15*t18*t8 - t23,
        )

    def input_forces(lean, pitch, steer, rider_lean, p):
        """Generalized forces of the unit input torques, 9x2 row-major."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, = p
        # rows: coordinates; columns: inputs
        return (
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            1,
            0,
            0,
            0,
            0,
            1,
            0,
        )

    return {
        'configuration_terms': configuration_terms,
        'velocity_terms': velocity_terms,
        'holonomic': holonomic,
        'heights': heights,
        'input_forces': input_forces,
    }
