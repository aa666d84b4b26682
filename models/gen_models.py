#!/usr/bin/env python3
"""Generate the URDF files in this folder: justin.urdf, planar2.urdf, ets7.urdf,
testbot/testbot.urdf and its two explicit twins (testbot/testbot_spring_explicit.urdf,
testbot/testbot_floating_explicit.urdf).

    python3 models/gen_models.py      # rewrites the .urdf files
    python3 models/check_urdf.py      # then verify them

Plain Python 3 (no numpy). Every number below carries its source; see
models/README.md for the full parameter tables. The .toml variant files are
hand-written, not generated; the testbot twins are derived from the testbot
variants (tomllib), so the two stay one source.
"""
import math
import os
import re
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
PI = math.pi
DEG = PI / 180.0


# ----------------------------------------------------------------------------
# small rotation helpers (3x3 as nested lists)
# ----------------------------------------------------------------------------
def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def rot_y(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rpy_to_mat(r, p, y):
    # URDF: R = Rz(yaw) * Ry(pitch) * Rx(roll)
    return matmul(rot_z(y), matmul(rot_y(p), rot_x(r)))


def mat_to_rpy(R):
    """URDF fixed-axis roll-pitch-yaw of a rotation matrix, gimbal-lock safe."""
    sp = -R[2][0]
    if abs(sp) > 1.0 - 1e-12:
        # pitch = +-pi/2; set yaw = 0 and solve roll from the remaining block
        p = math.copysign(PI / 2, sp)
        y = 0.0
        if sp > 0:   # R = Ry(pi/2) Rx(r): R01 = s, R11 = c
            r = math.atan2(R[0][1], R[1][1])
        else:        # R = Ry(-pi/2) Rx(r): R01 = -s, R11 = c
            r = math.atan2(-R[0][1], R[1][1])
    else:
        p = math.asin(max(-1.0, min(1.0, sp)))
        r = math.atan2(R[2][1], R[2][2])
        y = math.atan2(R[1][0], R[0][0])
    Q = rpy_to_mat(r, p, y)
    err = max(abs(Q[i][j] - R[i][j]) for i in range(3) for j in range(3))
    assert err < 1e-9, ("rpy conversion failed", R, (r, p, y), err)
    return (r, p, y)


def fmt(x):
    if abs(x) < 1e-12:
        x = 0.0
    s = "%.12g" % x
    return "0" if s == "-0" else s


def vec(v):
    return " ".join(fmt(x) for x in v)


# ----------------------------------------------------------------------------
# URDF writer
# ----------------------------------------------------------------------------
class Urdf:
    def __init__(self, name, header):
        self.name = name
        self.header = header
        self.items = []

    def comment(self, text):
        self.items.append("  <!-- %s -->" % text)

    def link(self, name, mass=None, com=(0, 0, 0), inertia=None, visual=None):
        out = ['  <link name="%s">' % name]
        if mass is not None:
            ixx, iyy, izz = inertia[:3]
            ixy, ixz, iyz = inertia[3:] if len(inertia) == 6 else (0.0, 0.0, 0.0)
            out += [
                "    <inertial>",
                '      <origin xyz="%s" rpy="0 0 0"/>' % vec(com),
                '      <mass value="%s"/>' % fmt(mass),
                '      <inertia ixx="%s" ixy="%s" ixz="%s" iyy="%s" iyz="%s" izz="%s"/>'
                % tuple(fmt(v) for v in (ixx, ixy, ixz, iyy, iyz, izz)),
                "    </inertial>",
            ]
        if visual is not None:
            out += ["    <visual>",
                    '      <origin xyz="%s" rpy="%s"/>' % (vec(visual[1]), vec(visual[2])),
                    "      <geometry>%s</geometry>" % visual[0],
                    "    </visual>"]
        if len(out) == 1:
            out = ['  <link name="%s"/>' % name]
        else:
            out.append("  </link>")
        self.items.append("\n".join(out))

    def joint(self, name, jtype, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0),
              axis=None, limit=None):
        out = ['  <joint name="%s" type="%s">' % (name, jtype),
               '    <parent link="%s"/>' % parent,
               '    <child link="%s"/>' % child,
               '    <origin xyz="%s" rpy="%s"/>' % (vec(xyz), vec(rpy))]
        if axis is not None:
            out.append('    <axis xyz="%s"/>' % vec(axis))
        if limit is not None:
            lo, hi, eff, vel = limit
            out.append('    <limit lower="%s" upper="%s" effort="%s" velocity="%s"/>'
                       % (fmt(lo), fmt(hi), fmt(eff), fmt(vel)))
        out.append("  </joint>")
        self.items.append("\n".join(out))

    def write(self, path):
        text = ['<?xml version="1.0"?>', "<!--"] + ["  " + l if l else "" for l in self.header] + \
               ["-->", '<robot name="%s">' % self.name, ""]
        text += [i + "\n" for i in self.items]
        text.append("</robot>\n")
        with open(path, "w") as f:
            f.write("\n".join(text))


def cyl_visual(direction, radius):
    """Cylinder from the link origin to `direction` (link frame)."""
    dx, dy, dz = direction
    L = math.sqrt(dx * dx + dy * dy + dz * dz)
    pitch = math.atan2(math.sqrt(dx * dx + dy * dy), dz)
    yaw = math.atan2(dy, dx)
    return ('<cylinder radius="%s" length="%s"/>' % (fmt(radius), fmt(L)),
            (dx / 2, dy / 2, dz / 2), (0.0, pitch, yaw))


def box_visual(size, center):
    return ('<box size="%s"/>' % vec(size), center, (0, 0, 0))


def sphere_visual(r, center):
    return ('<sphere radius="%s"/>' % fmt(r), center, (0, 0, 0))


def dh_origin(d, theta, a, alpha):
    """Craig/modified DH row -> URDF joint origin (joint axis = child z).
    T = Rx(alpha) Tx(a) Rz(theta + q) Tz(d)
    => xyz = (a, -d sin(alpha), d cos(alpha)), rpy = rpy(Rx(alpha) Rz(theta))."""
    xyz = (a, -d * math.sin(alpha), d * math.cos(alpha))
    rpy = mat_to_rpy(matmul(rot_x(alpha), rot_z(theta)))
    return xyz, rpy


# ============================================================================
# Justin
# ============================================================================
# rokin justin19_par.py: rows (d, theta, a, alpha)
DH_TORSO = [(0.1055, 0, 0, 0),
            (0, -PI / 2, 0, -PI / 2),
            (0, 0, 0.3, 0),
            (0, 0, 0.3, 0)]
DH_RIGHT = [(0, 0, 0, 0),
            (0, 0, 0, PI / 2),
            (0.4, -PI / 2, 0, -PI / 2),
            (0, 0, 0, PI / 2),
            (0.39, -PI, 0, -PI / 2),
            (0, PI / 2, 0, PI / 2),
            (0, -PI / 2, 0, PI / 2)]
DH_LEFT = [(0, 0, 0, PI),
           (0, 0, 0, PI / 2),
           (-0.4, -PI / 2, 0, -PI / 2),
           (0, 0, 0, PI / 2),
           (-0.39, 0, 0, -PI / 2),
           (0, PI / 2, 0, -PI / 2),
           (0, -PI / 2, 0, -PI / 2)]
# rokin head chain (pan, tilt), used only to place the fixed head mass at q_head = 0
DH_HEAD = [(0, 0, 0, 0), (0, 0, 0, -PI / 2)]

BASE_PLATE_Z = 0.10          # rokin comment: base plate ~10 cm above the floor
TORSO_BASE_Z = 0.5884        # rokin F_TORSO_BASE, above the base plate
C30, S30 = math.cos(30 * DEG), math.sin(30 * DEG)   # rokin prints 0.866 / 0.5
# rokin F_RIGHT_BASE / F_LEFT_BASE (on torso link 4); both are pure Ry rotations:
#   right: [[-0.866,0,0.5],[0,1,0],[-0.5,0,-0.866]] = Ry(150 deg)
#   left : [[ 0.866,0,0.5],[0,1,0],[-0.5,0, 0.866]] = Ry( 30 deg)
R_MOUNT_RIGHT = [[-C30, 0, S30], [0, 1, 0], [-S30, 0, -C30]]
R_MOUNT_LEFT = [[C30, 0, S30], [0, 1, 0], [-S30, 0, C30]]
P_MOUNT_RIGHT = (0.190, 0.088, -0.256)
P_MOUNT_LEFT = (0.190, 0.088, 0.256)
# rokin F_HEAD_BASE (on torso link 4)
R_HEAD_BASE = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
P_HEAD_BASE = (0.235, 0.088, 0.0)
# rokin F_RIGHT_TCP = F_LEFT_TCP (on arm link 7)
R_TCP = [[-1, 0, 0], [0, 0, 1], [0, 1, 0]]
P_TCP = (0.0, 0.118, 0.0)

# rokin masses.py (CAD), CoM in each link's own DH frame [m]
M_TORSO = [4.651, 5.470, 2.925, 5.759]
COM_TORSO = [(1.3342422e-3, 15.386544e-3, 7.4260405e-3),
             (218.59133e-3, -13.019641e-3, 6.2231342e-3),
             (153.20139e-3, -22.720538e-3, 1.9282567e-3),
             (53.666155e-3, 74.570502e-3, 0.68257189e-3)]
M_ARM = [2.637, 2.326, 2.239, 2.204, 1.101, 1.641, 0.675]
COM_RIGHT = [(-0.41410813e-3, 20.290376e-3, -45.943169e-3),
             (-0.029078800e-3, 114.06515e-3, 16.447191e-3),
             (-0.030257825e-3, 16.511890e-3, -113.29461e-3),
             (-0.030879429e-3, 113.74485e-3, 16.369065e-3),
             (0.10916025e-3, 21.900792e-3, -105.62437e-3),
             (0.49984737e-3, -7.8452020e-3, -8.7059954e-3),
             (29.083180e-3, 78.114352e-3, 19.575027e-3)]
COM_LEFT = [(0.41410813e-3, -20.290376e-3, 45.943169e-3),
            (0.029078800e-3, -114.06515e-3, 16.447191e-3),
            (-0.030257825e-3, -16.511890e-3, 113.29461e-3),
            (-0.030879429e-3, -113.74485e-3, -16.369065e-3),
            (-0.10916025e-3, 21.900792e-3, 105.62437e-3),
            (0.49984737e-3, -7.8452020e-3, 8.7059954e-3),
            (29.083180e-3, 78.114352e-3, -19.575027e-3)]
M_HAND, COM_HAND = 2.0, (0.0, 0.0, 0.10)         # rokin masses.py (hand), EST
M_HEAD, COM_HEAD = 3.0, (0.01, -0.14, 0.0)       # rokin masses.py (head, in head frame 2), EST


def cyl_inertia(m, r, L):
    """(I_axial, I_transverse) of a solid cylinder about its CoM."""
    return m * r * r / 2.0, m * (3 * r * r + L * L) / 12.0


def box_inertia(m, sx, sy, sz):
    return (m * (sy * sy + sz * sz) / 12.0, m * (sx * sx + sz * sz) / 12.0,
            m * (sx * sx + sy * sy) / 12.0)


# Inertias (EST, principal, about CoM, expressed in the link's DH frame).
# Long axis chosen from where the next joint / the CoM lies in that frame:
#   torso 1: pan housing, axis z1 (vertical)     torso 2,3: along x (next joint at (0.3,0,0))
#   chest  : frame 4 has x4 = up, y4 = forward, z4 = left (at q = 0)
#   arm 1,3,5: along z (CoM on -z / +z)           arm 2,4: along y (next joint at (0,+-0.4,0), (0,+-0.39,0))
_t1a, _t1t = cyl_inertia(4.651, 0.10, 0.15)      # EST: r = 0.10 m, h = 0.15 m pan housing
_t2a, _t2t = cyl_inertia(5.470, 0.08, 0.30)      # parameter file: cylinder r 0.08, L 0.3
_t3a, _t3t = cyl_inertia(2.925, 0.08, 0.30)
# chest box: 0.3 m high (x4) x 0.25 m deep (y4) x 0.5 m wide (z4)
_chest = box_inertia(5.759, 0.30, 0.25, 0.50)
I_TORSO = [(_t1t, _t1t, _t1a),
           (_t2a, _t2t, _t2t),
           (_t3a, _t3t, _t3t),
           _chest]
_LWR = (0.0156, 0.0153, 0.0044)   # rtt_lwr CAD links 2-4, (transverse, transverse, axial)
I_ARM = [(_LWR[0], _LWR[1], _LWR[2]),     # arm 1: long axis z1
         (_LWR[0], _LWR[2], _LWR[1]),     # arm 2: long axis y2
         (_LWR[0], _LWR[1], _LWR[2]),     # arm 3: long axis z3
         (_LWR[0], _LWR[2], _LWR[1]),     # arm 4: long axis y4
         (0.0061, 0.0056, 0.0025),        # arm 5: long axis z5
         (0.003, 0.003, 0.003),           # arm 6
         (0.001, 0.001, 0.001)]           # arm 7
I_HAND = (0.008, 0.008, 0.005)            # in the tool frame, long axis z
I_HEAD = (0.4 * 3.0 * 0.1 ** 2,) * 3      # sphere r = 0.1 m

# Limits: rokin (rad); effort/velocity: LWR4+ (arms), EST (torso effort),
# rokin MAX_JOINT_VELOCITY = 100 deg/s (torso velocity)
LIM_TORSO = [(-120 * DEG, 120 * DEG), (-90 * DEG, 90 * DEG), (0.0, 135 * DEG),
             (-135 * DEG, 0.0)]   # torso 4: rokin's linear constraint 0 <= q2+q3 <= 135 deg
EFF_TORSO = [300.0, 300.0, 300.0, 300.0]   # EST
VEL_TORSO = [100 * DEG] * 4
LIM_ARM = [(-170 * DEG, 170 * DEG), (-120 * DEG, 120 * DEG), (-170 * DEG, 170 * DEG),
           (-120 * DEG, 120 * DEG), (-170 * DEG, 170 * DEG), (-45.1 * DEG, 80 * DEG),
           (-45 * DEG, 135 * DEG)]
EFF_ARM = [176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0]
VEL_ARM = [v * DEG for v in (110, 110, 128, 128, 204, 184, 184)]


def next_origin(rows, k):
    d, th, a, al = rows[k]
    return (a, -d * math.sin(al), d * math.cos(al))


def justin():
    u = Urdf("justin", [
        "Justin-like humanoid upper body on a flexible mobile base (2 passive DOF).",
        "GENERATED by models/gen_models.py; edit that script, not this file.",
        "Sources: rokin (a-doering/rokin, Justin19 justin19_par.py / masses.py) for",
        "kinematics, masses, CoMs and limits; LWR4+ URDFs for arm effort/velocity;",
        "inertias, hand, head, platform and torso efforts are estimates (EST).",
        "See models/README.md. Every link frame below the torso base is the rokin",
        "(Craig / modified DH) frame, so the rokin CoMs apply unchanged.",
        "Heights: floor z = 0; base plate z = 0.10; torso base z = 0.10 + 0.5884.",
        "torso_joint_4 is NOT independent: q4 = -(q2 + q3) (see justin.toml).",
    ])
    u.link("world")
    u.comment("flexible base: roll (about x) then pitch (about y), pivot at floor level")
    u.link("base_roll_link", 0.01, (0, 0, 0), (1e-5, 1e-5, 1e-5))
    u.joint("base_roll", "revolute", "world", "base_roll_link", axis=(1, 0, 0),
            limit=(-0.1, 0.1, 1e4, 10.0))
    u.link("platform", 150.0, (0, 0, 0.25), box_inertia(150.0, 0.8, 0.6, 0.5),
           visual=box_visual((0.8, 0.6, 0.5), (0, 0, 0.25)))
    u.joint("base_pitch", "revolute", "base_roll_link", "platform", axis=(0, 1, 0),
            limit=(-0.1, 0.1, 1e4, 10.0))
    u.link("torso_base")
    u.joint("torso_base_joint", "fixed", "platform", "torso_base",
            xyz=(0, 0, BASE_PLATE_Z + TORSO_BASE_Z))

    u.comment("torso: 4 revolute joints, modified DH (rokin DH_TORSO)")
    parent = "torso_base"
    for k in range(4):
        name = "torso_link_%d" % (k + 1)
        xyz, rpy = dh_origin(*DH_TORSO[k])
        if k < 3:
            vis = cyl_visual(next_origin(DH_TORSO, k + 1), 0.08) if k > 0 else \
                cyl_visual((0, 0, -0.1055), 0.10)
        else:
            vis = box_visual((0.30, 0.25, 0.50), (0.12, 0.05, 0.0))
        u.link(name, M_TORSO[k], COM_TORSO[k], I_TORSO[k], visual=vis)
        lo, hi = LIM_TORSO[k]
        u.joint("torso_joint_%d" % (k + 1), "revolute", parent, name, xyz, rpy,
                axis=(0, 0, 1), limit=(lo, hi, EFF_TORSO[k], VEL_TORSO[k]))
        parent = name

    for side, rows, coms, Rm, pm in (("right", DH_RIGHT, COM_RIGHT, R_MOUNT_RIGHT, P_MOUNT_RIGHT),
                                     ("left", DH_LEFT, COM_LEFT, R_MOUNT_LEFT, P_MOUNT_LEFT)):
        u.comment("%s arm: mount frame on the chest (rokin F_%s_BASE), 7 revolute joints "
                  "(rokin DH_%s), tool frame (rokin F_%s_TCP), hand" % (side, side.upper(),
                                                                       side.upper(), side.upper()))
        mount = "%s_arm_mount" % side
        u.link(mount)
        u.joint("%s_arm_mount_joint" % side, "fixed", "torso_link_4", mount, pm, mat_to_rpy(Rm))
        parent = mount
        for k in range(7):
            name = "%s_arm_link_%d" % (side, k + 1)
            xyz, rpy = dh_origin(*rows[k])
            if k < 6:
                nxt = next_origin(rows, k + 1)
            else:
                nxt = P_TCP
            if math.sqrt(sum(x * x for x in nxt)) < 1e-6:
                nxt = tuple(2 * c for c in coms[k])
            u.link(name, M_ARM[k], coms[k], I_ARM[k], visual=cyl_visual(nxt, 0.06))
            lo, hi = LIM_ARM[k]
            u.joint("%s_arm_joint_%d" % (side, k + 1), "revolute", parent, name, xyz, rpy,
                    axis=(0, 0, 1), limit=(lo, hi, EFF_ARM[k], VEL_ARM[k]))
            parent = name
        hand = "%s_hand" % side
        u.link(hand, M_HAND, COM_HAND, I_HAND, visual=cyl_visual((0, 0, 0.2), 0.04))
        u.joint("%s_hand_joint" % side, "fixed", parent, hand, P_TCP, mat_to_rpy(R_TCP))

    # head: rokin F_HEAD_BASE * DH_HEAD(q_head = 0); CoM (0.01, -0.14, 0) in that frame
    u.comment("head (pan/tilt frozen at 0): fixed at rokin F_HEAD_BASE * DH_HEAD(0)")
    R = R_HEAD_BASE
    p = list(P_HEAD_BASE)
    for row in DH_HEAD:
        xyz, _ = dh_origin(*row)
        d, th, a, al = row
        Rj = matmul(rot_x(al), rot_z(th))
        p = [p[i] + sum(R[i][k] * xyz[k] for k in range(3)) for i in range(3)]
        R = matmul(R, Rj)
    u.link("head", M_HEAD, COM_HEAD, I_HEAD, visual=sphere_visual(0.1, COM_HEAD))
    u.joint("head_joint", "fixed", "torso_link_4", "head", p, mat_to_rpy(R))
    u.write(os.path.join(HERE, "justin.urdf"))


# ============================================================================
# planar2: vertical-plane 3-DOF chain (base + 2 links), all axes along +y
# ============================================================================
def planar2():
    u = Urdf("planar2", [
        "Validation model with a closed-form H, c, g (models/README.md).",
        "GENERATED by models/gen_models.py. All joint axes are +y; links lie along +x",
        "at q = 0; gravity -z, so motion is in the vertical x-z plane.",
        "A positive rotation about +y turns +x towards -z (the links go DOWN).",
    ])
    u.link("world")
    # base_link: rotating platform, m 5, CoM (0.2,0,0), Iyy 0.1 (Ixx 0.01, Izz 0.1 valid fillers)
    u.link("base_link", 5.0, (0.2, 0, 0), (0.01, 0.1, 0.1),
           visual=cyl_visual((0.4, 0, 0), 0.05))
    u.joint("base", "revolute", "world", "base_link", axis=(0, 1, 0),
            limit=(-PI, PI, 1000.0, 10.0))
    # link1: m 2, L 1.0, rod Iyy = Izz = m L^2 / 12, Ixx small
    u.link("link1", 2.0, (0.5, 0, 0), (1e-4, 2.0 * 1.0 ** 2 / 12, 2.0 * 1.0 ** 2 / 12),
           visual=cyl_visual((1.0, 0, 0), 0.03))
    u.joint("joint1", "revolute", "base_link", "link1", (0.4, 0, 0), axis=(0, 1, 0),
            limit=(-PI, PI, 1000.0, 10.0))
    u.link("link2", 1.0, (0.4, 0, 0), (1e-4, 1.0 * 0.8 ** 2 / 12, 1.0 * 0.8 ** 2 / 12),
           visual=cyl_visual((0.8, 0, 0), 0.03))
    u.joint("joint2", "revolute", "link1", "link2", (1.0, 0, 0), axis=(0, 1, 0),
            limit=(-PI, PI, 1000.0, 10.0))
    u.write(os.path.join(HERE, "planar2.urdf"))


# ============================================================================
# ets7: ETS-VII-like free-floating space robot
# ============================================================================
ETS_M = [35.0, 22.5, 21.9, 16.5, 26.0, 18.5]          # Yoshida 2003 / ets7_linkparam.m
ETS_L = [0.350, 0.870, 0.630, 0.275, 0.277, 0.532]
ETS_IZZ = [1.69, 3.75, 2.53, 0.072, 0.13, 0.26]
ETS_J1 = (-0.79, -0.29, 1.00)     # ets7_linkparam.m LP.c0: joint 1 from the satellite CoM
ETS_J2_OFFSET = 0.28              # ets7_linkparam.m link_offset(1)


def ets7_inertias():
    out = []
    # link 1 extends along its own joint axis z; Izz = 1.69 is its axial moment.
    # Transverse moments (EST): solid cylinder whose radius reproduces Izz
    m, L, Iz = ETS_M[0], ETS_L[0], ETS_IZZ[0]
    r2 = 2 * Iz / m
    It = m * (3 * r2 + L * L) / 12
    out.append((It, It, Iz))
    # links 2-6 extend along x (perpendicular to their joint); Izz is a transverse
    # moment, used for both transverse axes (as ets7_linkparam.m does); axial (x)
    # moment EST: solid cylinder r = 0.10 m.
    for k in range(1, 6):
        m, Iz = ETS_M[k], ETS_IZZ[k]
        out.append((m * 0.1 ** 2 / 2, Iz, Iz))
    return out


ETS_AXES = [(0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0)]
ETS_LIM = (-PI, PI, 200.0, 1.0)   # EST


def ets7():
    u = Urdf("ets7", [
        "ETS-VII-like free-floating space robot: satellite + 6R arm.",
        "GENERATED by models/gen_models.py. Masses, lengths, Izz, satellite inertia:",
        "Yoshida (IJRR 2003) as in IshiharaNamazu/floating_manipulator_spacedyn",
        "ets7_linkparam.m. Joint axes, Ixx/Iyy and limits are EST (models/README.md).",
        "The free base is a chain float_x/y/z (prismatic) then float_roll/pitch/yaw",
        "(revolute about x, y, z); the satellite frame is at its CoM.",
    ])
    u.link("world")
    tiny_m, tiny_i = 1e-6, (1e-9, 1e-9, 1e-9)
    prev = "world"
    for name, jtype, axis in (("float_x", "prismatic", (1, 0, 0)),
                              ("float_y", "prismatic", (0, 1, 0)),
                              ("float_z", "prismatic", (0, 0, 1)),
                              ("float_roll", "revolute", (1, 0, 0)),
                              ("float_pitch", "revolute", (0, 1, 0)),
                              ("float_yaw", "revolute", (0, 0, 1))):
        child = "satellite" if name == "float_yaw" else name + "_link"
        if child == "satellite":
            u.link("satellite", 2550.0, (0, 0, 0),
                   (6200.0, 3540.0, 7090.0, 48.2, 78.5, -29.2),
                   visual=box_visual((2.0, 2.0, 2.0), (0, 0, 0)))
        else:
            u.link(child, tiny_m, (0, 0, 0), tiny_i)
        lim = (-100.0, 100.0, 1e4, 100.0) if jtype == "prismatic" else (-PI, PI, 1e4, 10.0)
        u.joint(name, jtype, prev, child, axis=axis, limit=lim)
        prev = child
    inert = ets7_inertias()
    # joint origins in the parent frame
    origins = [ETS_J1,
               (ETS_J2_OFFSET, 0, ETS_L[0]),
               (ETS_L[1], 0, 0), (ETS_L[2], 0, 0), (ETS_L[3], 0, 0), (ETS_L[4], 0, 0)]
    for k in range(6):
        name = "arm_link_%d" % (k + 1)
        if k == 0:
            com, tip = (0, 0, ETS_L[0] / 2), (0, 0, ETS_L[0])
        else:
            com, tip = (ETS_L[k] / 2, 0, 0), (ETS_L[k], 0, 0)
        u.link(name, ETS_M[k], com, inert[k], visual=cyl_visual(tip, 0.08))
        u.joint("arm_joint_%d" % (k + 1), "revolute", prev, name, origins[k],
                axis=ETS_AXES[k], limit=ETS_LIM)
        prev = name
    u.link("end_effector")
    u.joint("end_effector_joint", "fixed", prev, "end_effector", (ETS_L[5], 0, 0))
    u.write(os.path.join(HERE, "ets7.urdf"))


# ----------------------------------------------------------------------------
# testbot: a humanoid-like test model written by us (no real robot's data)
# ----------------------------------------------------------------------------
# What it exercises (models/README.md, "testbot"): base coordinates declared
# only in the variant (the URDF's root is the pelvis), 102 moving joints of
# which most are locked by glob patterns, <mimic> fingers, point-mass leaf
# links (zero inertia), a round-off inertia (an antenna whose smallest
# principal moment is slightly negative), a <texture/> without filename in a
# material, continuous and prismatic joints, and meshes that do not exist.
# All numbers are chosen (round, plausible for a 60 kg humanoid), none
# measured. The explicit twins write the variant's virtual base joints and
# locked joints out as URDF joints, for the equivalence test.

TB_MIMIC = 0.7          # distal phalanx follows the middle one: q_distal = 0.7 q_middle
TB_FINGERS = (("thumb", 0.03, -0.02), ("index", 0.03, -0.09), ("middle", 0.01, -0.095),
              ("ring", -0.01, -0.09), ("little", -0.03, -0.08))   # (name, y, z) on the palm (right)
TB_SIDES = (("left", 1.0), ("right", -1.0))


def tb_box(m, sx, sy, sz):
    ixx, iyy, izz = box_inertia(m, sx, sy, sz)
    return (ixx, iyy, izz, 0.0, 0.0, 0.0)


def tb_cyl_z(m, r, L):
    a, t = cyl_inertia(m, r, L)
    return (t, t, a, 0.0, 0.0, 0.0)


def tb_cyl_y(m, r, L):
    a, t = cyl_inertia(m, r, L)
    return (t, a, t, 0.0, 0.0, 0.0)


def testbot_tree():
    """(links, joints) of testbot in file order. A link: dict(name, mass, com,
    inertia (ixx, iyy, izz, ixy, ixz, iyz) or None, mesh); a joint: dict(name,
    type, parent, child, xyz, rpy, axis, limit (lower, upper, effort,
    velocity) or None, mimic (joint, multiplier) or None)."""
    links, joints = [], []

    def L(name, mass=None, com=(0, 0, 0), inertia=None, mesh=None):
        links.append(dict(name=name, mass=mass, com=com, inertia=inertia, mesh=mesh))

    def J(name, jtype, parent, child, xyz, axis=None, limit=None, rpy=(0, 0, 0), mimic=None):
        joints.append(dict(name=name, type=jtype, parent=parent, child=child, xyz=xyz, rpy=rpy,
                           axis=axis, limit=limit, mimic=mimic))

    X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)
    # trunk: pelvis (root) -> torso_lift (prismatic) -> waist yaw, pitch -> chest -> neck -> head
    L("pelvis", 8.0, (0, 0, 0.02), tb_box(8.0, 0.2, 0.3, 0.15), "pelvis.dae")
    L("pelvis_imu", 0.05, (0, 0, 0), (0, 0, 0, 0, 0, 0))     # point mass (zero inertia), fixed leaf
    J("pelvis_imu_joint", "fixed", "pelvis", "pelvis_imu", (0.02, 0, 0.05))
    L("lift_link", 2.0, (0, 0, 0.05), tb_cyl_z(2.0, 0.08, 0.1))
    J("torso_lift", "prismatic", "pelvis", "lift_link", (0, 0, 0.1), Z, (0.0, 0.1, 500.0, 0.2))
    L("waist_link", 2.0, (0, 0, 0.03), tb_cyl_z(2.0, 0.08, 0.08))
    J("waist_yaw", "revolute", "lift_link", "waist_link", (0, 0, 0.1), Z, (-1.5, 1.5, 150.0, 2.0))
    L("chest", 12.0, (0, 0, 0.22), tb_box(12.0, 0.2, 0.35, 0.4), "chest.dae")
    J("waist_pitch", "revolute", "waist_link", "chest", (0, 0, 0.08), Y, (-0.5, 1.2, 150.0, 2.0))
    L("backpack", 3.0, (-0.05, 0, 0.0), tb_box(3.0, 0.1, 0.25, 0.3))
    J("backpack_slide", "prismatic", "chest", "backpack", (-0.15, 0, 0.25), X, (0.01, 0.08, 50.0, 0.1))
    L("neck_link", 0.5, (0, 0, 0.03), tb_cyl_z(0.5, 0.04, 0.06))
    J("neck_yaw", "revolute", "chest", "neck_link", (0, 0, 0.45), Z, (-1.2, 1.2, 20.0, 3.0))
    L("head", 3.0, (0.02, 0, 0.1), (0.012, 0.012, 0.012, 0, 0, 0), "head.dae")
    J("neck_pitch", "revolute", "neck_link", "head", (0, 0, 0.06), Y, (-0.6, 0.6, 20.0, 3.0))
    L("head_camera", 0.1, (0, 0, 0), (0, 0, 0, 0, 0, 0))     # point mass sensor
    J("head_camera_joint", "fixed", "head", "head_camera", (0.1, 0, 0.12))
    # antenna: CAD-style round-off, principal moments (-3.5e-8, 9e-8, 9e-8)
    L("head_antenna", 0.01, (0, 0, 0.02), (9e-8, 9e-8, -3.5e-8, 0, 0, 0))
    J("head_antenna_joint", "fixed", "head", "head_antenna", (-0.05, 0, 0.2))
    for side, s in TB_SIDES:
        L(side + "_eye_yaw_link", 0.02, (0, 0, 0), (1e-6, 1e-6, 1e-6, 0, 0, 0))
        J(side + "_eye_yaw", "revolute", "head", side + "_eye_yaw_link", (0.09, 0.03 * s, 0.1), Z,
          (-0.6, 0.6, 1.0, 5.0))
        L(side + "_eye", 0.02, (0, 0, 0), (2e-6, 2e-6, 2e-6, 0, 0, 0), side + "_eye.dae")
        J(side + "_eye_pitch", "revolute", side + "_eye_yaw_link", side + "_eye", (0, 0, 0), Y,
          (-0.5, 0.5, 1.0, 5.0))
        L(side + "_eyelid", 0.005, (0.005, 0, 0), (2e-7, 2e-7, 2e-7, 0, 0, 0))
        # limits exclude 0: a list-form lock holds it at 0 clamped, i.e. 0.1
        J(side + "_eyelid", "revolute", side + "_eye", side + "_eyelid", (0, 0, 0), X, (0.1, 1.0, 1.0, 5.0))
    # arms, hanging down at q = 0
    for side, s in TB_SIDES:
        p = side + "_"
        chain = [("shoulder_pitch", Y, (0, 0.2 * s, 0.38), 1.0, (-3.0, 3.0, 80.0, 2.0)),
                 ("shoulder_roll", X, (0, 0.05 * s, 0), 1.0, (-1.5, 1.5, 80.0, 2.0)),
                 ("shoulder_yaw", Z, (0, 0, -0.05), 2.0, (-2.5, 2.5, 50.0, 2.0)),
                 ("elbow", Y, (0, 0, -0.28), 1.5, (-2.4, 0.0, 50.0, 2.0)),
                 ("wrist_yaw", Z, (0, 0, -0.25), 0.3, (-2.5, 2.5, 10.0, 3.0)),
                 ("wrist_pitch", Y, (0, 0, -0.03), 0.3, (-1.2, 1.2, 10.0, 3.0)),
                 ("wrist_roll", X, (0, 0, -0.03), 0.4, None)]     # continuous
        parent = "chest"
        for k, (jn, axis, xyz, m, lim) in enumerate(chain):
            child = p + ("hand" if jn == "wrist_roll" else jn + "_link")
            long = 0.25 if jn in ("shoulder_yaw", "elbow") else 0.05
            L(child, m, (0, 0, -long / 2), tb_cyl_z(m, 0.04, long),
              (p + "hand.dae") if jn == "wrist_roll" else None)
            J(p + jn, "continuous" if lim is None else "revolute", parent, child, xyz, axis, lim)
            parent = child
        # fingers: spread (z), proximal, middle, distal (y); distal mimics middle
        for f, fy, fz in TB_FINGERS:
            q = p + "hand_" + f + "_"
            segs = [("spread", Z, (0, fy * -s, fz), 0.01, 0.01, (-0.3, 0.3, 1.0, 3.0)),
                    ("proximal", Y, (0, 0, -0.01), 0.02, 0.04, (0.0, 1.5, 1.0, 3.0)),
                    ("middle", Y, (0, 0, -0.04), 0.015, 0.03, (0.0, 1.6, 1.0, 3.0)),
                    ("distal", Y, (0, 0, -0.03), 0.01, 0.02, (0.0, 1.2, 1.0, 3.0))]
            parent = p + "hand"
            for seg, axis, xyz, m, long, lim in segs:
                child = q + seg + "_link"
                L(child, m, (0, 0, -long / 2), tb_cyl_z(m, 0.008, long))
                J(q + seg, "revolute", parent, child, xyz, axis, lim,
                  mimic=(q + "middle", TB_MIMIC) if seg == "distal" else None)
                parent = child
            L(q + "tip", 0.005, (0, 0, 0), (0, 0, 0, 0, 0, 0))    # point-mass fingertip sensor
            J(q + "tip_joint", "fixed", parent, q + "tip", (0, 0, -0.02))
    # legs with toes and heel/ball wheels
    for side, s in TB_SIDES:
        p = side + "_"
        chain = [("hip_yaw", Z, (0, 0.1 * s, -0.05), 1.0, 0.05, (-1.0, 1.0, 100.0, 2.0)),
                 ("hip_roll", X, (0, 0, -0.05), 1.0, 0.05, (-0.6, 0.6, 150.0, 2.0)),
                 ("hip_pitch", Y, (0, 0, 0), 5.0, 0.4, (-2.0, 0.8, 150.0, 2.0)),
                 ("knee", Y, (0, 0, -0.42), 3.0, 0.38, (0.0, 2.4, 150.0, 2.0)),
                 ("ankle_pitch", Y, (0, 0, -0.4), 0.5, 0.05, (-1.0, 1.0, 80.0, 2.0)),
                 ("ankle_roll", X, (0, 0, -0.03), 1.0, 0.05, (-0.5, 0.5, 80.0, 2.0))]
        parent = "pelvis"
        for jn, axis, xyz, m, long, lim in chain:
            child = p + ("foot" if jn == "ankle_roll" else jn + "_link")
            if jn == "ankle_roll":
                L(child, m, (0.04, 0, -0.03), tb_box(m, 0.22, 0.1, 0.04), p + "foot.stl")
            else:
                L(child, m, (0, 0, -long / 2), tb_cyl_z(m, 0.06, long))
            J(p + jn, "revolute", parent, child, xyz, axis, lim)
            parent = child
        for k in range(1, 6):
            q = "%stoe_%d_" % (p, k)
            L(q + "pitch_link", 0.01, (0.01, 0, 0), (2e-7, 2e-7, 2e-7, 0, 0, 0))
            J(q + "pitch", "revolute", p + "foot", q + "pitch_link", (0.15, (0.03 - 0.015 * (k - 1)) * s, -0.05), Y,
              (-0.5, 0.8, 2.0, 3.0))
            L(q + "curl_link", 0.01, (0.008, 0, 0), (1e-7, 1e-7, 1e-7, 0, 0, 0))
            J(q + "curl", "revolute", q + "pitch_link", q + "curl_link", (0.02, 0, 0), Y, (0.0, 1.0, 1.0, 3.0))
        for w, x in (("heel", -0.06), ("ball", 0.12)):
            n = "%s%s_wheel" % (p, w)
            L(n + "_link", 0.1, (0, 0, 0), tb_cyl_y(0.1, 0.02, 0.01))
            J(n, "continuous", p + "foot", n + "_link", (x, 0, -0.06), Y)
    return links, joints


def tb_glob(pattern, name):
    """The loader's glob (controller/src/lock.rs): `*` any run, `?` one character."""
    rx = "".join(".*" if c == "*" else "." if c == "?" else re.escape(c) for c in pattern)
    return re.fullmatch(rx, name) is not None


def tb_locks(variant, joints):
    """joint -> lock value, as the loader resolves `lock` (list: 0 clamped into
    the limits; table: the value; a locked mimic follows its source)."""
    spec = variant.get("lock", [])
    entries = [(p, None) for p in spec] if isinstance(spec, list) else list(spec.items())
    out = {}
    for pattern, value in entries:
        for j in joints:
            if j["type"] == "fixed" or not tb_glob(pattern, j["name"]):
                continue
            if value is None:
                lo, hi = j["limit"][:2] if j["limit"] and j["type"] != "continuous" else (-math.inf, math.inf)
                v = lo if lo > 0 else hi if hi < 0 else 0.0
            else:
                v = value
            assert out.get(j["name"], v) == v, ("conflicting lock values", j["name"])
            out[j["name"]] = v
    for j in joints:
        if j["mimic"] and j["name"] in out:
            src, mult = j["mimic"]
            out[j["name"]] = 0.0 + mult * out[src]
    return out


def tb_num(x, exact):
    """Numbers as in testbot.urdf (%.12g); recomputed ones exactly (repr)."""
    return repr(float(x)) if exact else fmt(x)


def write_testbot(path, name, header, links, joints, base=None, locks=None):
    """Write testbot (or a twin: `base` = the variant's declared base entries
    written as URDF joints above the pelvis, `locks` = joints written fixed)."""
    locks = locks or {}
    out = ['<?xml version="1.0"?>', "<!--"] + ["  " + l if l else "" for l in header] + \
          ["-->", '<robot name="%s">' % name, "",
           "  <!-- visual-only: a texture without a filename (urdf-rs alone rejects it) -->",
           '  <material name="skin"><texture/><color rgba="0.8 0.7 0.6 1"/></material>', ""]

    def link(l):
        lines = ['  <link name="%s">' % l["name"]]
        if l["mass"] is not None:
            ixx, iyy, izz, ixy, ixz, iyz = l["inertia"]
            lines += ["    <inertial>",
                      '      <origin xyz="%s" rpy="0 0 0"/>' % vec(l["com"]),
                      '      <mass value="%s"/>' % fmt(l["mass"]),
                      '      <inertia ixx="%s" ixy="%s" ixz="%s" iyy="%s" iyz="%s" izz="%s"/>'
                      % tuple(fmt(v) for v in (ixx, ixy, ixz, iyy, iyz, izz)),
                      "    </inertial>"]
        if l.get("mesh"):
            lines += ["    <visual>",
                      '      <geometry><mesh filename="package://testbot_description/meshes/%s"/></geometry>'
                      % l["mesh"],
                      '      <material name="skin"/>',
                      "    </visual>",
                      "    <collision>",
                      '      <geometry><mesh filename="package://testbot_description/meshes/%s"/></geometry>'
                      % l["mesh"],
                      "    </collision>"]
        lines.append("  </link>")
        return "\n".join(lines) if len(lines) > 2 else '  <link name="%s"/>' % l["name"]

    def joint(name, jtype, parent, child, xyz, rpy, axis=None, limit=None, mimic=None, exact=False):
        lines = ['  <joint name="%s" type="%s">' % (name, jtype),
                 '    <parent link="%s"/>' % parent,
                 '    <child link="%s"/>' % child,
                 '    <origin xyz="%s" rpy="%s"/>' % (" ".join(tb_num(x, exact) for x in xyz),
                                                    " ".join(tb_num(x, exact) for x in rpy))]
        if axis is not None:
            lines.append('    <axis xyz="%s"/>' % vec(axis))
        if limit is not None:
            lines.append('    <limit lower="%s" upper="%s" effort="%s" velocity="%s"/>' % tuple(fmt(v) for v in limit))
        elif jtype == "continuous":
            lines.append('    <limit effort="1" velocity="10"/>')
        if mimic is not None:
            lines.append('    <mimic joint="%s" multiplier="%s" offset="0"/>' % (mimic[0], fmt(mimic[1])))
        lines.append("  </joint>")
        return "\n".join(lines)

    items = []
    if base:
        items.append("  <!-- the variant's declared base coordinates, written out (virtual_base.rs) -->")
        items.append(link(dict(name="world", mass=None)))
        prev, prev_pivot = "world", (0.0, 0.0, 0.0)
        for k, b in enumerate(base):
            last = k == len(base) - 1
            child = b["joint"] + "_link"
            items.append(link(dict(name=child, mass=None) if last else
                              dict(name=child, mass=1e-6, com=(0, 0, 0), inertia=(1e-9, 1e-9, 1e-9, 0, 0, 0))))
            pivot = b.get("pivot", [0.0, 0.0, 0.0])
            items.append(joint(b["joint"], b["type"], prev, child, [p - q for p, q in zip(pivot, prev_pivot)],
                               (0, 0, 0), b["axis"], (-1e3, 1e3, 0.0, 1e3), exact=True))
            prev, prev_pivot = child, pivot
        items.append(joint(prev + "_to_pelvis", "fixed", prev, "pelvis", [-p for p in prev_pivot], (0, 0, 0),
                           exact=True))
        items.append("")
    for l in links:
        items.append(link(l))
    items.append("")
    for j in joints:
        if j["name"] in locks:
            v = locks[j["name"]]
            xyz = [float(fmt(x)) for x in j["xyz"]]
            rpy = [float(fmt(x)) for x in j["rpy"]]
            R = rpy_to_mat(*rpy)
            n = math.sqrt(sum(a * a for a in j["axis"]))
            axis = [a / n for a in j["axis"]]
            if j["type"] == "prismatic":
                xyz = [xyz[i] + sum(R[i][k] * axis[k] for k in range(3)) * v for i in range(3)]
            else:
                rpy = mat_to_rpy(matmul(R, axis_rotation(axis, v)))
            exact = v != 0.0
            items.append(joint(j["name"], "fixed", j["parent"], j["child"], xyz if exact else j["xyz"],
                               rpy if exact else j["rpy"], exact=exact))
        else:
            items.append(joint(j["name"], j["type"], j["parent"], j["child"], j["xyz"], j["rpy"], j["axis"],
                               j["limit"], j["mimic"]))
    items.append("")
    items.append('  <gazebo reference="pelvis"><material>Gazebo/Grey</material></gazebo>')
    with open(path, "w") as f:
        f.write("\n".join(out + items + ["</robot>", ""]))


def axis_rotation(a, t):
    """Rotation by t about the unit axis a (Rodrigues)."""
    c, s = math.cos(t), math.sin(t)
    x, y, z = a
    return [[c + (1 - c) * x * x, (1 - c) * x * y - s * z, (1 - c) * x * z + s * y],
            [(1 - c) * y * x + s * z, c + (1 - c) * y * y, (1 - c) * y * z - s * x],
            [(1 - c) * z * x - s * y, (1 - c) * z * y + s * x, c + (1 - c) * z * z]]


TB_HEADER = [
    "testbot: a humanoid-like TEST model, written by us (no real robot's data).",
    "GENERATED by models/gen_models.py; see models/README.md (testbot) for what it",
    "exercises. No base joints: the variants declare them. Meshes do not exist.",
]


# testbot lives in models/testbot/ (its variants are test models, not robots
# a scenario names by bare name; models/*.toml are those).
TB_DIR = "testbot"


def testbot():
    links, joints = testbot_tree()
    os.makedirs(os.path.join(HERE, TB_DIR), exist_ok=True)
    write_testbot(os.path.join(HERE, TB_DIR, "testbot.urdf"), "testbot", TB_HEADER, links, joints)


def testbot_twin(variant):
    """testbot_<variant>_explicit.urdf: the variant's base and locks written out."""
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), TB_DIR, "testbot_%s.toml" % variant),
              "rb") as f:
        v = tomllib.load(f)
    links, joints = testbot_tree()
    header = ["testbot with the declared base and the locked joints of testbot_%s.toml" % variant,
              "written out as URDF joints (GENERATED by models/gen_models.py), for",
              "controller/tests/testbot.rs: both must give the same dynamics."]
    os.makedirs(os.path.join(HERE, TB_DIR), exist_ok=True)
    write_testbot(os.path.join(HERE, TB_DIR, "testbot_%s_explicit.urdf" % variant), "testbot", header, links, joints,
                  base=v["base"], locks=tb_locks(v, joints))


def testbot_spring_explicit():
    testbot_twin("spring")


def testbot_floating_explicit():
    testbot_twin("floating")


if __name__ == "__main__":
    justin()
    planar2()
    ets7()
    testbot()
    testbot_spring_explicit()
    testbot_floating_explicit()
    print("wrote justin.urdf, planar2.urdf, ets7.urdf, testbot/testbot.urdf, testbot/testbot_spring_explicit.urdf, "
          "testbot/testbot_floating_explicit.urdf in", HERE)
