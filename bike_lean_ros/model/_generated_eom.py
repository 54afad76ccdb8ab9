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

PARAMETER_NAMES = ('w', 'c', 'lam', 'g', 'rR', 'mR', 'IRxx', 'IRyy', 'mBF', 'xBF', 'zBF', 'IBFxx', 'IBFyy', 'IBFzz', 'IBFxz', 'mBR', 'xBR', 'zBR', 'IBRxx', 'IBRyy', 'IBRzz', 'IBRxz', 'hR', 'xH', 'zH', 'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz', 'rF', 'mF', 'IFxx', 'IFyy', 'k9', 'c9')
COORDINATES = ('x', 'y', 'yaw', 'lean', 'pitch', 'rear_wheel_angle', 'steer', 'front_wheel_angle', 'rider_lean')
BODIES = ('R', 'BF', 'BR', 'H', 'F')
# Blocks of the flat outputs, row-major; the functions return only the entries that are not
# identically zero, at these positions of the flat layout.
CONFIGURATION_LAYOUT = (('J', (30, 9)), ('K', (30, 9)), ('constraint_matrix', (5, 9)))
VELOCITY_LAYOUT = (('force_terms', (30, 1)), ('constraint_rate', (5, 1)))
CONFIGURATION_NONZERO = (0, 1, 2, 9, 10, 12, 21, 27, 28, 29, 31, 36, 37, 38, 39, 40, 47, 48, 49, 54, 55, 56, 57, 58, 62, 63, 64, 65, 66, 67, 71, 74, 75, 76, 80, 81, 82, 83, 84, 85, 87, 90, 91, 92, 93, 94, 96, 101, 102, 103, 105, 108, 109, 110, 112, 114, 117, 118, 119, 120, 121, 123, 128, 129, 130, 132, 137, 138, 146, 148, 149, 155, 156, 164, 165, 173, 175, 182, 183, 191, 192, 197, 200, 201, 202, 209, 210, 211, 218, 219, 220, 222, 227, 228, 229, 236, 237, 238, 240, 245, 246, 247, 254, 255, 256, 259, 263, 264, 267, 270, 271, 272, 279, 280, 282, 291, 297, 298, 299, 301, 306, 307, 308, 309, 310, 317, 318, 319, 324, 325, 326, 327, 328, 332, 333, 334, 335, 336, 337, 341, 344, 345, 346, 350, 351, 352, 353, 354, 355, 357, 360, 361, 362, 363, 364, 366, 371, 372, 373, 375, 378, 379, 380, 382, 384, 387, 388, 389, 390, 391, 393, 398, 399, 400, 402, 407, 408, 416, 418, 419, 425, 426, 434, 435, 443, 445, 452, 453, 461, 462, 463, 467, 470, 471, 472, 479, 480, 481, 485, 488, 489, 490, 492, 497, 498, 499, 506, 507, 508, 510, 515, 516, 517, 524, 525, 526, 529, 533, 534, 537, 540, 541, 544, 545, 549, 550, 558, 559, 560, 561, 562, 564, 565, 567, 568, 569, 570, 571, 573, 574, 578, 579, 580, 582)
VELOCITY_NONZERO = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34)
# Generalized forces of unit input torques: rows COORDINATES, columns the inputs (rider
# lean, rear wheel, steer torque).
INPUT_FORCES = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))


def build(sin, cos, tan, sqrt):
    """Return the generated functions bound to these elementary functions."""
    def configuration_terms(yaw, lean, pitch, steer, rider_lean, p):
        """J and K (M = J^T K) and the constraint matrix A, flattened row-major."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, k9, c9, = p
        t0 = cos(yaw)
        t1 = sin(yaw)
        t2 = sin(lean)
        t3 = rR*t2
        t4 = -t3
        t5 = -t1
        t6 = cos(lean)
        t7 = rR*t6
        t8 = sin(pitch)
        t9 = t8*xBF
        t10 = cos(pitch)
        t11 = rR + zBF
        t12 = t10*t11*t2 - t2*t9 - t3
        t13 = -t10*t11 + t9
        t14 = -t13
        t15 = t2**2
        t16 = t10*xBF
        t17 = t11*t8
        t18 = t10*t6
        t19 = t18*xBF
        t20 = t6*t8
        t21 = t11*t20
        t22 = t19 + t21
        t23 = t15*t16 + t15*t17 + t22*t6
        t24 = t13*t6 + t7
        t25 = t16*t2 + t17*t2
        t26 = -t19*t2 - t2*t21 + t2*t22
        t27 = t13*t2 + t3
        t28 = -t22
        t29 = cos(rider_lean)
        t30 = t2*t29
        t31 = sin(rider_lean)
        t32 = t31*t6
        t33 = t10*t32 + t30
        t34 = hR + zBR
        t35 = t10*t34
        t36 = t20*t34
        t37 = t2*t31
        t38 = t10*t29*t6 - t37
        t39 = t38*xBR
        t40 = t36 + t39
        t41 = t31*t8
        t42 = t29*t8
        t43 = t42*xBR
        t44 = -rR
        t45 = -hR - t44
        t46 = t10*t45
        t47 = t2*t46 + t4
        t48 = t33*t35 - t33*t43 + t40*t41 + t47
        t49 = t8**2
        t50 = t31*xBR
        t51 = -t35 + t43
        t52 = -t29*t49*t50 + t35*t41 + t41*t51
        t53 = t8*xBR
        t54 = t10*t29*t34 + t10*t45 - t29**2*t53 - t31**2*t53
        t55 = -t34
        t56 = t41*t55
        t57 = t45*t8
        t58 = t6**2
        t59 = t34*t8
        t60 = xBR*(-t10*t30 - t32)
        t61 = -t10*t37 + t29*t6
        t62 = t15*t57 + t2*t33*t59 - t33*t60 + t40*t61 + t57*t58
        t63 = t34*t49
        t64 = t37*t63 - t41*t60 - t46*t6 + t51*t61 + t7
        t65 = t2*t29*t34*t8 + t2*t45*t8 - t29*t60 - t50*t61
        t66 = t55*t61
        t67 = -t33*t36 - t33*t39 + t33*t40
        t68 = -t32*t63 + t33*t51 - t39*t41 - t47
        t69 = -t20*t45 - t29*t39 - t29*t59*t6 - t33*t50
        t70 = t33*t55
        t71 = sin(steer)
        t72 = sin(lam)
        t73 = t72*t8
        t74 = cos(lam)
        t75 = -t10*t71*t74 + t71*t73
        t76 = rF + zH
        t77 = t71*t74
        t78 = t72**2
        t79 = cos(steer)
        t80 = t74**2
        t81 = t78 + t79*t80
        t82 = t72*t74
        t83 = t72*t74 - t79*t82
        t84 = t10*t83
        t85 = -t8*t81 + t84
        t86 = t2*t77 + t6*t85
        t87 = t76*t86
        t88 = -w + xH
        t89 = t71*t72
        t90 = t78*t79 + t80
        t91 = t8*t83
        t92 = t10*t90 - t91
        t93 = -t2*t89 + t6*t92
        t94 = -t87 + t88*t93
        t95 = t2*t79
        t96 = t10*t72
        t97 = t74*t8
        t98 = t71*t96 + t71*t97
        t99 = t6*t98 + t95
        t100 = t8*t90 + t84
        t101 = t100*t88
        t102 = t10*t81 + t91
        t103 = t96 + t97
        t104 = tan(lam)
        t105 = c - rR*t104 + w
        t106 = t105*t74
        t107 = t103*t106
        t108 = t107*t2
        t109 = 1/t74
        t110 = t10*t74 - t73
        t111 = c - rF*t104
        t112 = -rF + t105*t72*t74 - t111*t82 - t44
        t113 = t111*t74
        t114 = t113*t99
        t115 = t110*t6
        t116 = t113*t75
        t117 = t115*t116
        t118 = -t103*t114 + t117
        t119 = t108 - t109*t110*t112*t2 + t118 + t3
        t120 = -t101*t99 + t102*t76*t99 - t119 + t75*t94
        t121 = t102*t76
        t122 = t100*t88 - t121
        t123 = -t101*t75 + t121*t75 + t122*t75
        t124 = -t76*t77 - t88*t89
        t125 = t103*t113
        t126 = t109*t112
        t127 = t110*t126
        t128 = -t107 + t127
        t129 = t125*t79 + t128
        t130 = -t101*t79 + t121*t79 + t124*t75 + t129
        t131 = -t72*t76 + t74*t88
        t132 = -t116 + t131*t75
        t133 = -t2*t98 + t6*t79
        t134 = t88*(-t2*t92 - t6*t89)
        t135 = -t2*t85 + t6*t71*t74
        t136 = t110*t2
        t137 = t113*t133
        t138 = t115*t137
        t139 = -t103*t126
        t140 = t139*t15
        t141 = t106*t115
        t142 = t139*t6
        t143 = t141 - t142
        t144 = -t105*t110*t15*t74 + t114*t136 + t138 + t140 - t143*t6
        t145 = t133*t94 - t134*t99 + t135*t76*t99 - t144
        t146 = -t128
        t147 = t146*t6 + t7
        t148 = -t103*t137 - t116*t136 + t147
        t149 = t122*t133 - t134*t75 + t135*t75*t76 + t148
        t150 = t110*t113
        t151 = -t105*t110*t2*t74 + t139*t2
        t152 = t150*t95 + t151
        t153 = t124*t133 - t134*t79 + t135*t76*t79 - t152
        t154 = t131*t133 - t137
        t155 = t88*t93
        t156 = -t141*t2 + t142*t2 + t143*t2
        t157 = -t155*t99 + t156 + t87*t99 + t94*t99
        t158 = t146*t2 + t3
        t159 = t118 + t158
        t160 = t122*t99 - t155*t75 + t159 + t75*t87
        t161 = t6*t79
        t162 = -t141 + t142
        t163 = t150*t161 + t162
        t164 = t124*t99 - t155*t79 + t163 + t79*t87
        t165 = -t114 + t131*t99
        t166 = -t119
        t167 = -t116
        t168 = -t144
        t169 = -t152
        t170 = -t114
        t171 = -t20
        t172 = -t79*t96 - t79*t97
        t173 = t172*t6 + t2*t71
        t174 = t10*t74*t79 - t73*t79
        t175 = mR*t0
        t176 = mR*t1
        t177 = mR*t3
        t178 = mBF*t0
        t179 = mBF*t1
        t180 = mBR*t0
        t181 = mBR*t1
        t182 = mH*t0
        t183 = mH*t1
        t184 = mF*t0
        t185 = mF*t1
        t186 = 1/sqrt(t110**2*t58 + t173**2)
        t187 = rF*t186
        t188 = t115*t187
        t189 = t174*t188
        t190 = t173*t187
        t191 = t190*t99
        t192 = -t170 - t191
        t193 = t190*t75
        t194 = -t167 - t193
        t195 = t103*t190
        t196 = -t125 - t189 + t195
        t197 = t111*t74*t79 - t190*t79
        t198 = t110*t161
        t199 = t188*t71
        t200 = -t113 + t190
        t201 = -t172*t2 + t6*t71
        t202 = t188*t201
        # the entries of CONFIGURATION_LAYOUT at CONFIGURATION_NONZERO
        return (
            t0,
            t1,
            t4,
            t5,
            t0,
            t7,
            t3,
            t0,
            t1,
            t12,
            t14,
            t5,
            t0,
            t23,
            t24,
            t25,
            t26,
            t27,
            t28,
            t0,
            t1,
            t48,
            t52,
            t54,
            t56,
            t5,
            t0,
            t62,
            t64,
            t65,
            t66,
            t67,
            t68,
            t69,
            t70,
            t0,
            t1,
            t120,
            t123,
            t130,
            t132,
            t5,
            t0,
            t145,
            t149,
            t153,
            t154,
            t157,
            t160,
            t164,
            t165,
            t0,
            t1,
            t166,
            t129,
            t167,
            t5,
            t0,
            t168,
            t148,
            t169,
            -t137,
            t156,
            t159,
            t163,
            t170,
            t171,
            t10,
            t2,
            1.0,
            1.0,
            t18,
            t8,
            t171,
            t10,
            t2,
            1.0,
            t18,
            t8,
            t171,
            t10,
            1.0,
            t33,
            t41,
            t29,
            t38,
            t42,
            -t31,
            t86,
            t102,
            t77,
            t72,
            t99,
            t75,
            t79,
            t93,
            t100,
            -t89,
            t74,
            t173,
            t174,
            t71,
            t99,
            t75,
            t79,
            1.0,
            t115,
            t103,
            1.0,
            t175,
            t176,
            -t177,
            -t176,
            t175,
            mR*t7,
            t177,
            t178,
            t179,
            mBF*t12,
            mBF*t14,
            -t179,
            t178,
            mBF*t23,
            mBF*t24,
            mBF*t25,
            mBF*t26,
            mBF*t27,
            mBF*t28,
            t180,
            t181,
            mBR*t48,
            mBR*t52,
            mBR*t54,
            mBR*t56,
            -t181,
            t180,
            mBR*t62,
            mBR*t64,
            mBR*t65,
            mBR*t66,
            mBR*t67,
            mBR*t68,
            mBR*t69,
            mBR*t70,
            t182,
            t183,
            mH*t120,
            mH*t123,
            mH*t130,
            mH*t132,
            -t183,
            t182,
            mH*t145,
            mH*t149,
            mH*t153,
            mH*t154,
            mH*t157,
            mH*t160,
            mH*t164,
            mH*t165,
            t184,
            t185,
            mF*t166,
            mF*t129,
            -mF*t116,
            -t185,
            t184,
            mF*t168,
            mF*t148,
            mF*t169,
            -mF*t137,
            mF*t156,
            mF*t159,
            mF*t163,
            -mF*t114,
            -IRxx*t20,
            IRxx*t10,
            IRyy*t2,
            IRyy,
            IRyy,
            IRxx*t18,
            IRxx*t8,
            -IBFxx*t20 + IBFxz*t10*t6,
            IBFxx*t10 + IBFxz*t8,
            IBFyy*t2,
            IBFyy,
            -IBFxz*t20 + IBFzz*t10*t6,
            IBFxz*t10 + IBFzz*t8,
            -IBRxx*t20 + IBRxz*t38,
            IBRxx*t10 + IBRxz*t42,
            -IBRxz*t31,
            IBRxx,
            IBRyy*t33,
            IBRyy*t41,
            IBRyy*t29,
            -IBRxz*t20 + IBRzz*t38,
            IBRxz*t10 + IBRzz*t42,
            -IBRzz*t31,
            IBRxz,
            IHxx*t86 + IHxz*t93,
            IHxx*t102 + IHxz*t100,
            IHxx*t77 - IHxz*t89,
            IHxx*t72 + IHxz*t74,
            IHyy*t99,
            IHyy*t75,
            IHyy*t79,
            IHxz*t86 + IHzz*t93,
            IHxz*t102 + IHzz*t100,
            IHxz*t77 - IHzz*t89,
            IHxz*t72 + IHzz*t74,
            IFxx*t173,
            IFxx*t174,
            IFxx*t71,
            IFyy*t99,
            IFyy*t75,
            IFyy*t79,
            IFyy,
            IFxx*t115,
            IFxx*t103,
            IFxx,
            t0,
            t1,
            rR,
            rR,
            t5,
            t0,
            t0,
            t1,
            t103*t192 - t108 - t117 + t127*t2 + t189*t99 + t4,
            t103*t194 + t189*t75 + t196*t75,
            t103*t197 + t128 + t174*t187*t198 - t199*t75,
            t200*t75,
            t189 - t195,
            t5,
            t0,
            t106*t110*t15 - t136*t192 - t138 - t140 + t143*t6 + t202*t99,
            t133*t196 - t136*t194 + t147 + t202*t75,
            rF*t110*t186*t201*t6*t79 - t133*t199 - t136*t197 - t151,
            t133*t200,
            t136*t190 + t202,
            -t114*t115 + t115*t191 + t115*t192 + t156,
            t115*t193 + t115*t194 + t158 + t196*t99,
            t115*t197 + t162 + t190*t198 - t199*t99,
            t200*t99,
        )

    def velocity_terms(yaw, lean, pitch, steer, rider_lean, x_d, y_d, yaw_d, lean_d, pitch_d, rear_wheel_angle_d, steer_d, front_wheel_angle_d, rider_lean_d, p):
        """Body force terms b (f = J^T b) and d/dt(A) u at du/dt = 0, flattened."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, k9, c9, = p
        t0 = cos(lean)
        t1 = t0*yaw_d
        t2 = lean_d*rR
        t3 = sin(lean)
        t4 = t0**2
        t5 = yaw_d**2
        t6 = rR*t5
        t7 = t3**2
        t8 = t6*t7
        t9 = lean_d**2*rR + t8
        t10 = t3*t4*t6 + t3*t9
        t11 = t0*t9
        t12 = g + t0*t8 - t11
        t13 = -2*lean_d*rR*t0*yaw_d
        t14 = cos(pitch)
        t15 = rR + zBF
        t16 = t3*yaw_d
        t17 = pitch_d + t16
        t18 = t17**2
        t19 = sin(pitch)
        t20 = lean_d*t19
        t21 = t1*t14
        t22 = t20 + t21
        t23 = lean_d*t14
        t24 = t1*t19
        t25 = t23 - t24
        t26 = -t15*t25 + t22*xBF
        t27 = lean_d*t0*t15*yaw_d - t18*xBF - t22*t26
        t28 = lean_d*t1
        t29 = -t15*t18 + t25*t26 - t28*xBF
        t30 = t17*t25
        t31 = t17*t22
        t32 = t16*t23
        t33 = pitch_d*t24
        t34 = lean_d*pitch_d*t14 - t32 - t33
        t35 = -lean_d*t19*t3*yaw_d + pitch_d*t20 + pitch_d*t21
        t36 = -t35
        t37 = t15*t31 - t15*t36 + t30*xBF + t34*xBF
        t38 = t14*t29
        t39 = t19*t27
        t40 = -rR
        t41 = -hR - t40
        t42 = -t18*t41 - t25**2*t41
        t43 = t22*t25*t41 + t28*t41
        t44 = cos(rider_lean)
        t45 = hR + zBR
        t46 = pitch_d*t44
        t47 = sin(rider_lean)
        t48 = t20*t47
        t49 = t3*t44
        t50 = t0*t47
        t51 = t14*t50
        t52 = t49 + t51
        t53 = t46 + t48 + t52*yaw_d
        t54 = t53**2
        t55 = rider_lean_d + t25
        t56 = pitch_d*t47
        t57 = t20*t44
        t58 = t3*t47
        t59 = t0*t14*t44 - t58
        t60 = -t56 + t57 + t59*yaw_d
        t61 = -t45*t55 + t60*xBR
        t62 = t23*t56
        t63 = t0*t19
        t64 = -rider_lean_d*t56 + rider_lean_d*t57 + t62 + yaw_d*(lean_d*t0*t44 + rider_lean_d*t0*t14*t44 - rider_lean_d*t58 - t23*t58 - t56*t63)
        t65 = -t45*t54 + t55*t61 - t64*xBR
        t66 = t45*t64 - t54*xBR - t60*t61
        t67 = t53*t55
        t68 = -t36*t45 + t45*t53*t60 + t67*xBR + xBR*(-rider_lean_d*t46 - rider_lean_d*t48 + t23*t46 + yaw_d*(-lean_d*t50 - rider_lean_d*t49 - rider_lean_d*t51 - t23*t49 - t46*t63))
        t69 = t0*t44 - t14*t58
        t70 = t31*t41 - t36*t41
        t71 = -t14*t49 - t50
        t72 = t19*t3
        t73 = -rR*t3*t4*t5 - t3*t9
        t74 = -g - rR*t0*t5*t7 + t11
        t75 = cos(lam)
        t76 = t75**2
        t77 = cos(steer)
        t78 = sin(lam)
        t79 = t78**2
        t80 = t76 + t77*t79
        t81 = t19*t80
        t82 = t75*t78
        t83 = t75*t78 - t77*t82
        t84 = t14*t83
        t85 = t81 + t84
        t86 = rF + zH
        t87 = pitch_d*t77
        t88 = sin(steer)
        t89 = t19*t78
        t90 = t14*t75
        t91 = t88*t89 - t88*t90
        t92 = lean_d*t91
        t93 = t3*t77
        t94 = t14*t78
        t95 = t19*t75
        t96 = t88*t94 + t88*t95
        t97 = t0*t96
        t98 = t93 + t97
        t99 = t87 + t92 + t98*yaw_d
        t100 = t99**2
        t101 = -w + xH
        t102 = pitch_d*t88
        t103 = steer_d*t78
        t104 = t19*t77
        t105 = steer_d*t75
        t106 = t14*t77
        t107 = t102*t94 + t102*t95 + t103*t104 - t105*t106
        t108 = t3*t88
        t109 = t3*t96
        t110 = -t102*t89 + t102*t90 + t103*t106 + t104*t105
        t111 = lean_d*t0*t77 - lean_d*t109 - steer_d*t108 + t0*t110
        t112 = lean_d*t107 - steer_d*t102 + t111*yaw_d
        t113 = t76*t77 + t79
        t114 = t113*t14
        t115 = t19*t83
        t116 = t114 + t115
        t117 = t113*t19
        t118 = -t117 + t84
        t119 = t0*t118 + t108*t75
        t120 = lean_d*t116 + t102*t75 + t103 + t119*yaw_d
        t121 = t14*t80
        t122 = -t115 + t121
        t123 = t0*t122 - t108*t78
        t124 = lean_d*t85 - t102*t78 + t105 + t123*yaw_d
        t125 = t101*t124 - t120*t86
        t126 = -t100*t86 - t101*t112 + t120*t125
        t127 = -t100*t101 + t112*t86 - t124*t125
        t128 = t120*t99
        t129 = steer_d*t88
        t130 = t129*t82
        t131 = pitch_d*t84 + t130*t19
        t132 = t0*t88
        t133 = t118*t3
        t134 = pitch_d*t115
        t135 = t129*t79
        t136 = t132*t78
        t137 = t122*t3
        t138 = t101*t128 + t101*(lean_d*(pitch_d*t121 + t130*t14 - t134 - t135*t19) - t103*t87 + yaw_d*(-lean_d*t136 - lean_d*t137 + t0*(-pitch_d*t81 - t131 - t135*t14) - t103*t93)) + t124*t86*t99 - t86*(lean_d*(-pitch_d*t117 - t129*t14*t76 + t131) + t105*t87 + yaw_d*(lean_d*t132*t75 - lean_d*t133 + t0*(-pitch_d*t114 + steer_d*t14*t75*t78*t88 + steer_d*t19*t76*t88 - t134) + t105*t93))
        t139 = t14*t75*t77 - t77*t89
        t140 = t94 + t95
        t141 = lean_d*t140
        t142 = t14*t75 - t89
        t143 = t1*t142 + t141
        t144 = steer_d + t143
        t145 = tan(lam)
        t146 = c - rF*t145
        t147 = t146*t75
        t148 = t100*t147 + t144**2*t147
        t149 = -pitch_d*t14*t75 + pitch_d*t89
        t150 = -t149
        t151 = lean_d*t142
        t152 = -t151*t16
        t153 = pitch_d*t94
        t154 = pitch_d*t95
        t155 = -t153 - t154
        t156 = lean_d*t150 + t1*t155 + t152
        t157 = -t77*t94 - t77*t95
        t158 = t0*t157
        t159 = t108 + t158
        t160 = lean_d*t139 + t102 + t159*yaw_d
        t161 = t147*t160
        t162 = -t147*t156 - t161*t99
        t163 = c - rR*t145 + w
        t164 = t163*t75
        t165 = 1/t75
        t166 = -rF - t146*t82 + t163*t75*t78 - t40
        t167 = -t140
        t168 = t1*t167 + t151
        t169 = t165*t166
        t170 = t143*t163*t75 - t168*t169
        t171 = lean_d*t0*t165*t166*yaw_d - t143*t170 - t164*t18
        t172 = -t164*t28 + t168*t170 - t169*t18
        t173 = t112*t146*t75 - t144*t161
        t174 = t13 + t139*t148 + t140*t172 + t140*t173 + t142*t171 + t162*t91
        t175 = t0*t77 - t109
        t176 = t162*t175
        t177 = t157*t3
        t178 = t0*t88 - t177
        t179 = t148*t178
        t180 = -t136 - t137
        t181 = t0*t75*t88 - t133
        t182 = lean_d*t167
        t183 = t143*t169*t17 + t156*t164 + t164*t168*t17 - t169*(lean_d*t155 + t1*t149 - t16*t182)
        t184 = t0*t183
        t185 = t0*t142
        t186 = t167*t171
        t187 = t0*t186 + t148*t159 + t162*t98 + t172*t185 + t173*t185 + t183*t3 + t74
        t188 = t142*t3
        t189 = rear_wheel_angle_d + t17
        t190 = c9*rider_lean_d
        t191 = k9*rider_lean
        t192 = IBFxz*t25 + IBFzz*t22
        t193 = IBFxx*t25 + IBFxz*t22
        t194 = rider_lean_d*t44
        t195 = rider_lean_d*t47
        t196 = lean_d*pitch_d*t14*t44 + lean_d*t71*yaw_d - t17*t194 - t195*t22 - t24*t46
        t197 = IBRxz*t55 + IBRzz*t60
        t198 = lean_d*yaw_d
        t199 = IBRxx*t55 + IBRxz*t60
        t200 = t17*t77
        t201 = lean_d*pitch_d
        t202 = pitch_d*t1
        t203 = t168*t88
        t204 = t105*t200 - t105*t203 - t116*t202 + t118*t201 + t181*t198
        t205 = -t103*t200 + t103*t203 + t122*t201 + t180*t198 - t202*t85
        t206 = IHxz*t120 + IHzz*t124
        t207 = steer_d*t168
        t208 = lean_d*pitch_d*t96 + lean_d*t175*yaw_d - steer_d*t17*t88 - t202*t91 - t207*t77
        t209 = IHxx*t120 + IHxz*t124
        t210 = front_wheel_angle_d + t99
        t211 = yaw_d*sin(yaw)
        t212 = t211*x_d
        t213 = cos(yaw)
        t214 = t213*yaw_d
        t215 = t214*x_d
        t216 = t211*y_d
        t217 = t142**2
        t218 = t159**2 + t217*t4
        t219 = 1/sqrt(t218)
        t220 = rF*t219
        t221 = t159*t220
        t222 = steer_d*(-t147 + t221)
        t223 = lean_d*t132
        t224 = steer_d*t93
        t225 = lean_d*t177
        t226 = t14*t88
        t227 = t103*t226 + t105*t19*t88 + t87*t89 - t87*t90
        t228 = t0*t227
        t229 = t223 + t224 - t225 + t228
        t230 = t220*t229
        t231 = t218**(-3/2)
        t232 = lean_d*t0*t217*t3 - 1/2*t142*t4*(-2*t153 - 2*t154) - 1/2*t159*(2*t223 + 2*t224 - 2*t225 + 2*t228)
        t233 = rF*t231*t232
        t234 = t159*t233
        t235 = steer_d*(t230 + t234)
        t236 = t151*t3
        t237 = t139*t220
        t238 = t236*t237
        t239 = t0*t155
        t240 = t220*t239
        t241 = t139*t240
        t242 = steer_d*t19*t78*t88 - t105*t226 - t87*t94 - t87*t95
        t243 = t185*t220
        t244 = t242*t243
        t245 = t185*t233
        t246 = t139*t245
        t247 = t140*t230 + t140*t234 + t150*t221 + t238 - t241 - t244 - t246
        t248 = t150*t164
        t249 = t155*t169
        t250 = t142*t220
        t251 = t151*t93
        t252 = t0*t77
        t253 = steer_d*t250*t252
        t254 = steer_d*t132
        t255 = t142*t254
        t256 = t132*t91
        t257 = t155*t220
        t258 = t132*t250
        t259 = t146*t75*t77 - t221*t77
        t260 = t142*t233
        t261 = rF*steer_d*t159*t219*t88 - t105*t146*t88 - t230*t77 - t234*t77
        t262 = t0*t2
        t263 = t188*t92
        t264 = t0*t151
        t265 = t221*t98
        t266 = t146*t75*t98 - t265
        t267 = t139*t243
        t268 = t230*t98
        t269 = t111*t221
        t270 = t234*t98
        t271 = t111*t146*t75 - t268 - t269 - t270
        t272 = t221*t91
        t273 = t146*t75*t91 - t272
        t274 = rF*t140*t159*t219 - t140*t147 - t267
        t275 = t107*t221
        t276 = t230*t91
        t277 = t234*t91
        t278 = t107*t146*t75 - t275 - t276 - t277
        t279 = -t147*t150 + t247
        t280 = -lean_d*t93 - lean_d*t97 - t110*t3 - t254
        t281 = t155*t3
        t282 = t178*t220
        t283 = t236*t282
        t284 = t178*t240
        t285 = -lean_d*t108 - lean_d*t158 + steer_d*t0*t77 - t227*t3
        t286 = t243*t285
        t287 = t178*t245
        t288 = t149*t169
        t289 = t288*t3
        t290 = lean_d*t0
        t291 = t167*t169
        t292 = t132*t257
        t293 = t132*t260
        t294 = lean_d*t3
        t295 = -t0*t291 + t164*t185
        t296 = t164*t236
        t297 = t164*t239
        t298 = t0*t288
        t299 = t291*t294
        t300 = -t296 + t297 - t298 + t299
        t301 = t140*t163*t75 - t142*t169
        t302 = t248 - t249
        t303 = t147*t98
        t304 = t169*t182
        # the entries of VELOCITY_LAYOUT at VELOCITY_NONZERO
        return (
            2*mR*t1*t2,
            mR*t10,
            mR*t12,
            mBF*(-t13 - t14*t27 - t19*t29),
            mBF*(-t0*t37 + t10 + t3*t38 - t3*t39),
            mBF*(-t0*t38 + t0*t39 + t12 - t3*t37),
            mBR*(-t13 - t14*t43 - t14*t66 - t19*t42 - t19*t44*t65 - t19*t47*t68),
            mBR*(-t0*t70 + t14*t3*t42 - t43*t72 - t65*t71 - t66*t72 - t68*t69 - t73),
            mBR*(-t0*t14*t42 + t0*t19*t43 + t0*t19*t66 - t3*t70 - t52*t68 - t59*t65 - t74),
            mH*(-t116*t127 - t126*t85 - t138*t91 - t174),
            mH*(-t126*t180 - t127*t181 - t138*t175 + t142*t172*t3 + t142*t173*t3 + t167*t171*t3 - t176 - t179 - t184 - t73),
            mH*(-t119*t127 - t123*t126 - t138*t98 - t187),
            -mF*t174,
            mF*(t10 + t172*t188 + t173*t188 - t176 - t179 - t184 + t186*t3),
            -mF*t187,
            -IRxx*t189*t22 - IRxx*(-rear_wheel_angle_d*t22 - t35) + IRyy*t189*t22,
            -IRyy*t28,
            IRxx*t189*t25 - IRxx*(pitch_d*t23 + rear_wheel_angle_d*t25 - t32 - t33) - IRyy*t189*t25,
            -IBFxx*t36 - IBFxz*t34 + IBFyy*t17*t22 - t17*t192 + t190 + t191,
            -IBFyy*t28 + t192*t25 - t193*t22,
            -IBFxz*t36 - IBFyy*t30 - IBFzz*t34 + t17*t193,
            -IBRxx*t36 - IBRxz*t196 + IBRyy*t53*t60 - t190 - t191 - t197*t53,
            -IBRyy*(-t17*t195 + t194*t22 + t198*t69 - t24*t56 + t62) + t197*t55 - t199*t60,
            -IBRxz*t36 - IBRyy*t67 - IBRzz*t196 + t199*t53,
            -IHxx*t204 - IHxz*t205 + IHyy*t124*t99 - t206*t99,
            -IHyy*t208 + t120*t206 - t124*t209,
            -IHxz*t204 - IHyy*t128 - IHzz*t205 + t209*t99,
            -IFxx*t144*t210 - IFxx*(-front_wheel_angle_d*t144 + lean_d*pitch_d*t157 + lean_d*t178*yaw_d + steer_d*t17*t77 - t139*t202 - t207*t88) + IFyy*t144*t210,
            -IFyy*t208,
            IFxx*t160*t210 - IFxx*(front_wheel_angle_d*t160 + pitch_d*t151 - t140*t202 + t152) - IFyy*t160*t210,
            -t212 + t213*y_d*yaw_d,
            -t215 - t216,
            -front_wheel_angle_d*t247 + lean_d*(t107*t267 + t107*t274 + t140*t278 + t150*t273 - t237*t263 + t241*t91 + t244*t91 + t246*t91 + t279*t91) + pitch_d*(-t107*t258 + t108*t250*t92 + t139*t142*t233*t252 + t140*t261 + t150*t259 + t155*t237*t252 - t237*t251 - t237*t255 + t242*t250*t252 - t248 + t249 - t253*t91 - t256*t257 - t256*t260) + t107*t222 - t212 + t214*y_d + t235*t91 + yaw_d*(-t0*t141*t164 - t107*t147*t185 + t111*t267 + t140*t271 - t147*t239*t91 + t147*t263 + t150*t266 + t169*t264 - t238*t98 + t241*t98 + t244*t98 + t246*t98 - t248*t3 + t249*t3 - t262),
            front_wheel_angle_d*(t188*t230 + t188*t234 + t221*t264 + t221*t281 - t283 + t284 + t286 + t287) + lean_d*(t0*t302 + t107*t178*t243 + t175*t279 - t188*t278 - t2*t3 - t263*t282 - t264*t273 - t273*t281 + t274*t280 + t284*t91 + t286*t91 + t287*t91 - t294*t301) + pitch_d*(lean_d*rF*t142*t175*t219*t3*t88 + lean_d*t0*t142*t163*t75 + rF*t0*t142*t178*t231*t232*t77 + rF*t0*t142*t219*t285*t77 + rF*t0*t155*t178*t219*t77 + t155*t163*t3*t75 - t175*t253 - t175*t292 - t175*t293 - t178*t250*t254 - t188*t261 - t251*t282 - t258*t280 - t259*t264 - t259*t281 - t289 - t290*t291) + t175*t235 - t215 - t216 + t222*t280 + yaw_d*(2*lean_d*t0*t142*t163*t3*t75 + lean_d*t142*t146*t175*t3*t75 + rF*t0*t111*t142*t178*t219 + rF*t0*t142*t178*t231*t232*t98 + rF*t0*t142*t219*t285*t98 + rF*t0*t155*t178*t219*t98 - 2*t0*t291*t294 + t0*t300 - t147*t175*t239 - t147*t185*t280 + t155*t163*t7*t75 - t188*t271 - t264*t266 - t266*t281 - t283*t98 - t288*t7 - t294*t295),
            lean_d*(t111*t274 + t185*t275 + t185*t276 + t185*t277 + t185*t278 - t221*t263 - t236*t273 + t239*t272 + t239*t273 + t262 + t279*t98 + t290*t301 + t3*t302) + pitch_d*(lean_d*rF*t142*t219*t3*t88*t98 + rF*t0*t142*t159*t231*t232*t77 + rF*t0*t142*t219*t229*t77 + rF*t0*t155*t159*t219*t77 + t0*t142*t261 + t0*t155*t259 - t111*t258 - t221*t251 - t221*t255 - t236*t259 - t253*t98 - t292*t98 - t293*t98 + t296 - t297 + t298 - t299) + t111*t222 + t235*t98 + yaw_d*(-t0*t164*t281 + t0*t289 - t111*t147*t185 - t151*t164*t4 + t151*t164*t7 + t185*t268 + t185*t269 + t185*t270 + t185*t271 - t236*t265 - t236*t266 + t236*t303 + t239*t265 + t239*t266 - t239*t303 + t290*t295 + t3*t300 + t304*t4 - t304*t7),
        )

    def holonomic(lean, pitch, steer, p):
        """Height of the front contact point (zero on the ground) and its pitch derivative."""
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, k9, c9, = p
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
        w, c, lam, g, rR, mR, IRxx, IRyy, mBF, xBF, zBF, IBFxx, IBFyy, IBFzz, IBFxz, mBR, xBR, zBR, IBRxx, IBRyy, IBRzz, IBRxz, hR, xH, zH, mH, IHxx, IHyy, IHzz, IHxz, rF, mF, IFxx, IFyy, k9, c9, = p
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

    return {
        'configuration_terms': configuration_terms,
        'velocity_terms': velocity_terms,
        'holonomic': holonomic,
        'heights': heights,
    }
