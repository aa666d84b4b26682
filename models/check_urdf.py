#!/usr/bin/env python3
"""Check the URDFs and robot-variant files in this folder.

    python3 models/gen_models.py      # rewrites the three .urdf files
    python3 models/check_urdf.py      # then verify them (exit status 1 on any failure)

Plain Python 3.11 (xml.etree, tomllib; no numpy). For justin, planar2, ets7
(and testbot, see testbot() below):
  - every inertia positive definite (Sylvester) with principal moments
    (closed-form eigenvalues) satisfying the triangle inequality;
  - joint counts by type, joint order (full / independent), total masses;
  - the variant file's rules (those models/README.md documents);
  - the generator reproduces the URDF byte for byte;
  - justin: forward kinematics at q = 0 and at the poses, mirror symmetry of
    hands and shoulders, upper-body inertia about the floor pivot, base and
    cable frequencies implied by the variant's stiffness and damping;
  - planar2: the closed-form H, g, c of models/README.md against a generic
    Jacobian-based H = sum(m Jv^T Jv + Jw^T I Jw) built from the URDF.
"""
import fnmatch
import importlib.util
import math
import os
import random
import sys
import tempfile
import tomllib
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
FAILURES = []


def fail(msg):
    FAILURES.append(msg)
    print("  FAIL: " + msg)


def check(cond, msg):
    if not cond:
        fail(msg)
    return cond


# ----------------------------------------------------------------------------
# 3-vectors and 3x3 matrices as lists
# ----------------------------------------------------------------------------
def mm(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mv(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def tr(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def add(u, v):
    return [u[i] + v[i] for i in range(3)]


def sub(u, v):
    return [u[i] - v[i] for i in range(3)]


def dot(u, v):
    return sum(u[i] * v[i] for i in range(3))


def cross(u, v):
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def det3(a):
    return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))


EYE = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def rpy_to_mat(r, p, y):
    """URDF: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = [[1, 0, 0], [0, cr, -sr], [0, sr, cr]]
    ry = [[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]
    rz = [[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]
    return mm(rz, mm(ry, rx))


def axis_angle(a, t):
    c, s = math.cos(t), math.sin(t)
    x, y, z = a
    return [[c + (1 - c) * x * x, (1 - c) * x * y - s * z, (1 - c) * x * z + s * y],
            [(1 - c) * y * x + s * z, c + (1 - c) * y * y, (1 - c) * y * z - s * x],
            [(1 - c) * z * x - s * y, (1 - c) * z * y + s * x, c + (1 - c) * z * z]]


def sym_eigenvalues(a):
    """Eigenvalues of a symmetric 3x3 matrix, ascending (closed-form, trigonometric)."""
    p1 = a[0][1] ** 2 + a[0][2] ** 2 + a[1][2] ** 2
    if p1 == 0.0:
        return sorted([a[0][0], a[1][1], a[2][2]])
    q = (a[0][0] + a[1][1] + a[2][2]) / 3.0
    p2 = (a[0][0] - q) ** 2 + (a[1][1] - q) ** 2 + (a[2][2] - q) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    b = [[(a[i][j] - (q if i == j else 0.0)) / p for j in range(3)] for i in range(3)]
    r = max(-1.0, min(1.0, det3(b) / 2.0))
    phi = math.acos(r) / 3.0
    e1 = q + 2.0 * p * math.cos(phi)
    e3 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return sorted([e3, 3.0 * q - e1 - e3, e1])


def fmtv(v, nd=4):
    return "(" + ", ".join(("%." + str(nd) + "f") % (0.0 if abs(x) < 0.5 * 10 ** -nd else x) for x in v) + ")"


# ----------------------------------------------------------------------------
# URDF parsing, tree order, kinematics, inertia matrix
# ----------------------------------------------------------------------------
def floats(text, n=3):
    v = [float(x) for x in (text or " ".join(["0"] * n)).split()]
    assert len(v) == n, text
    return v


class Robot:
    def __init__(self, path):
        self.path = path
        root = ET.parse(path).getroot()
        self.name = root.get("name")
        self.links = {}   # name -> None or dict(mass, com, R, I)
        self.link_order = []
        for l in root.findall("link"):
            name = l.get("name")
            self.link_order.append(name)
            ine = l.find("inertial")
            if ine is None:
                self.links[name] = None
                continue
            org = ine.find("origin")
            com = floats(org.get("xyz")) if org is not None else [0.0] * 3
            rpy = floats(org.get("rpy")) if org is not None else [0.0] * 3
            i = ine.find("inertia")
            ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            self.links[name] = dict(mass=float(ine.find("mass").get("value")), com=com, R=rpy_to_mat(*rpy),
                                    I=[[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        self.joints = []
        for j in root.findall("joint"):
            org = j.find("origin")
            ax = j.find("axis")
            lim = j.find("limit")
            self.joints.append(dict(
                name=j.get("name"), type=j.get("type"),
                parent=j.find("parent").get("link"), child=j.find("child").get("link"),
                xyz=floats(org.get("xyz")) if org is not None else [0.0] * 3,
                rpy=floats(org.get("rpy")) if org is not None else [0.0] * 3,
                axis=floats(ax.get("xyz")) if ax is not None else [1.0, 0.0, 0.0],
                limit=None if lim is None else (float(lim.get("lower", "0")), float(lim.get("upper", "0"))),
                mimic=None if j.find("mimic") is None else j.find("mimic").get("joint"),
                multiplier=float(j.find("mimic").get("multiplier", "1")) if j.find("mimic") is not None else None))
        children = {j["child"] for j in self.joints}
        roots = [l for l in self.link_order if l not in children]
        assert len(roots) == 1, (path, roots)
        self.root = roots[0]
        # depth-first preorder over joints, a link's child joints in file order
        # (controller/src/urdf.rs), fixed joints kept here for kinematics
        self.dfs = []
        self.parent_joint = {}

        def visit(link):
            for j in self.joints:
                if j["parent"] == link:
                    self.dfs.append(j)
                    self.parent_joint[j["child"]] = j
                    visit(j["child"])
        visit(self.root)
        self.moving = [j["name"] for j in self.dfs if j["type"] != "fixed"]

    def ancestors(self, link):
        """Moving joints between the root and `link`, root first."""
        out = []
        while link in self.parent_joint:
            j = self.parent_joint[link]
            if j["type"] != "fixed":
                out.append(j)
            link = j["parent"]
        return out[::-1]

    def fk(self, q):
        """World frame (R, p) of every link; q maps moving-joint name -> value."""
        frames = {self.root: (EYE, [0.0, 0.0, 0.0])}
        self.axis_world = {}
        for j in self.dfs:
            Rp, pp = frames[j["parent"]]
            R = mm(Rp, rpy_to_mat(*j["rpy"]))
            p = add(pp, mv(Rp, j["xyz"]))
            n = math.sqrt(dot(j["axis"], j["axis"]))
            a = [x / n for x in j["axis"]]
            qj = q.get(j["name"], 0.0)
            if j["type"] in ("revolute", "continuous"):
                R = mm(R, axis_angle(a, qj))
            elif j["type"] == "prismatic":
                p = add(p, mv(R, [x * qj for x in a]))
            if j["type"] != "fixed":
                self.axis_world[j["name"]] = (mv(R, a), p)
            frames[j["child"]] = (R, p)
        return frames

    def mass_points(self, q, links=None):
        """(link, m, world CoM, world inertia about CoM) of every massive link."""
        frames = self.fk(q)
        out = []
        for name, l in self.links.items():
            if l is None or (links is not None and name not in links):
                continue
            R, p = frames[name]
            Rc = mm(R, l["R"])
            out.append((name, l["mass"], add(p, mv(R, l["com"])), mm(Rc, mm(l["I"], tr(Rc)))))
        return out

    def H(self, q):
        """Joint-space inertia in full coordinates (self.moving order), from Jacobians."""
        n = len(self.moving)
        idx = {name: k for k, name in enumerate(self.moving)}
        H = [[0.0] * n for _ in range(n)]
        for name, m, c, Iw in self.mass_points(q):
            cols = []
            for j in self.ancestors(name):
                a, o = self.axis_world[j["name"]]
                if j["type"] == "prismatic":
                    cols.append((idx[j["name"]], a, [0.0, 0.0, 0.0]))
                else:
                    cols.append((idx[j["name"]], cross(a, sub(c, o)), a))
            for i, vi, wi in cols:
                for k, vk, wk in cols:
                    H[i][k] += m * dot(vi, vk) + dot(wi, mv(Iw, wk))
        return H

    def gravity(self, q, g):
        """Generalized gravity g(q) = dV/dq (full coordinates)."""
        idx = {name: k for k, name in enumerate(self.moving)}
        out = [0.0] * len(self.moving)
        for name, m, c, _ in self.mass_points(q):
            for j in self.ancestors(name):
                a, o = self.axis_world[j["name"]]
                jv = a if j["type"] == "prismatic" else cross(a, sub(c, o))
                out[idx[j["name"]]] -= m * dot(jv, g)
        return out


def inertia_about_axis(points, axis, origin):
    """Moment of inertia of mass points (with CoM inertias) about a world axis."""
    n = math.sqrt(dot(axis, axis))
    a = [x / n for x in axis]
    tot = 0.0
    for _, m, c, Iw in points:
        r = sub(c, origin)
        perp = sub(r, [dot(r, a) * x for x in a])
        tot += dot(a, mv(Iw, a)) + m * dot(perp, perp)
    return tot


# ----------------------------------------------------------------------------
# generic checks
# ----------------------------------------------------------------------------
def check_inertias(rob):
    worst_ratio = 0.0
    n = 0
    for name, l in rob.links.items():
        if l is None:
            continue
        n += 1
        I, m = l["I"], l["mass"]
        check(m > 0.0, "%s: link %s mass %g <= 0" % (rob.name, name, m))
        minors = (I[0][0], I[0][0] * I[1][1] - I[0][1] ** 2, det3(I))
        check(all(x > 0.0 for x in minors),
              "%s: link %s inertia not positive definite (leading minors %s)" % (rob.name, name, minors))
        ev = sym_eigenvalues(I)
        tol = 1e-9 * max(abs(x) for x in ev)
        check(ev[0] + ev[1] >= ev[2] - tol,
              "%s: link %s principal moments %s violate the triangle inequality" % (rob.name, name, ev))
        worst_ratio = max(worst_ratio, ev[2] / (ev[0] + ev[1]))
    print("  inertias: %d links, all positive definite (Sylvester) and triangle-valid; "
          "worst I_max/(I_a+I_b) = %.3f" % (n, worst_ratio))


def joint_counts(rob):
    counts = {}
    for j in rob.joints:
        counts[j["type"]] = counts.get(j["type"], 0) + 1
        if j["limit"] is not None:
            check(j["limit"][0] <= j["limit"][1], "%s: joint %s lower > upper" % (rob.name, j["name"]))
    return counts


def check_generator(names):
    """Run gen_models.py into a temporary folder and compare byte for byte.
    `names`: generator functions, or (function, URDF path relative to models/)."""
    spec = importlib.util.spec_from_file_location("gen_models", os.path.join(HERE, "gen_models.py"))
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    files = []
    with tempfile.TemporaryDirectory() as tmp:
        gen.HERE = tmp
        for n in names:
            fn, rel = n if isinstance(n, tuple) else (n, n + ".urdf")
            getattr(gen, fn)()
            with open(os.path.join(tmp, rel)) as f:
                new = f.read()
            with open(os.path.join(HERE, rel)) as f:
                old = f.read()
            check(new == old, "%s differs from what gen_models.py writes; regenerate" % rel)
            files.append(rel)
    print("generator: gen_models.py reproduces %s byte for byte" % ", ".join(files))


# ----------------------------------------------------------------------------
# robot-variant files (the rules of controller/src/model.rs, variant.rs)
# ----------------------------------------------------------------------------
TOP = {"name", "urdf", "gravity", "base", "lock", "groups", "coupling", "poses"}
BASE = {"joint", "type", "axis", "pivot", "stiffness", "damping", "rest"}
COUPLING = {"joint", "sources", "offset", "cable"}
CABLE = {"stiffness", "damping"}
POSE = {"unit", "joints"}


class Variant:
    def __init__(self, path, rob):
        with open(path, "rb") as f:
            v = tomllib.load(f)
        self.v = v
        tag = os.path.basename(path)

        def known(d, allowed, where, required=()):
            for k in d:
                check(k in allowed, "%s: %s: unknown field `%s`" % (tag, where, k))
            for k in required:
                check(k in d, "%s: %s: missing field `%s`" % (tag, where, k))

        known(v, TOP, "top level", ("name", "urdf"))
        check(os.path.basename(v.get("urdf", "")) == os.path.basename(rob.path),
              "%s: urdf = %r, expected %s" % (tag, v.get("urdf"), os.path.basename(rob.path)))
        self.gravity = v.get("gravity", [0.0, 0.0, -9.81])
        check(len(self.gravity) == 3, "%s: gravity must have 3 entries" % tag)
        self.base = v.get("base", [])
        urdf_joints = {j["name"] for j in rob.joints}
        # declared base coordinates (not URDF joints) come first, above the root
        self.declared = [b for b in self.base if b.get("joint") not in urdf_joints]
        check(self.base[:len(self.declared)] == self.declared,
              "%s: declared base coordinates must precede the URDF ones" % tag)
        for b in self.declared:
            check(b.get("type") in ("revolute", "prismatic") and len(b.get("axis", [])) == 3
                  and any(b["axis"]), "%s: declared base `%s` needs type and a non-zero axis" % (tag, b.get("joint")))
        self.locked = resolve_locks(v.get("lock", []), rob, [b["joint"] for b in self.base], tag)
        order = [b["joint"] for b in self.declared] + [n for n in rob.moving if n not in self.locked]
        self.order = order
        pos = {n: i for i, n in enumerate(order)}

        def joint_ok(name, where):
            return check(name in pos, "%s: %s: unknown joint `%s`" % (tag, where, name))

        for k, b in enumerate(self.base):
            known(b, BASE, "base[%d]" % k, ("joint", "stiffness", "damping"))
            if joint_ok(b["joint"], "base[%d].joint" % k):
                check(pos[b["joint"]] == k, "%s: base[%d] `%s` is joint %d of the tree; base coordinates "
                      "must be the first joints in order" % (tag, k, b["joint"], pos[b["joint"]]))
            for w in ("stiffness", "damping"):
                x = b.get(w, 0.0)
                check(math.isfinite(x) and x >= 0.0, "%s: base[%d].%s = %r, must be finite >= 0" % (tag, k, w, x))
        nb = len(self.base)
        self.coupling = v.get("coupling", [])
        coupled = set()
        for k, c in enumerate(self.coupling):
            known(c, COUPLING, "coupling[%d]" % k, ("joint", "sources"))
            if "cable" in c:
                known(c["cable"], CABLE, "coupling[%d].cable" % k, ("stiffness", "damping"))
            j = c["joint"]
            if joint_ok(j, "coupling[%d].joint" % k):
                check(pos[j] >= nb, "%s: base coordinate `%s` cannot be coupled" % (tag, j))
            check(j not in coupled, "%s: joint `%s` is coupled twice" % (tag, j))
            coupled.add(j)
            for s in c["sources"]:
                joint_ok(s, "coupling[%d].sources.%s" % (k, s))
                check(s != j, "%s: joint `%s` coupled to itself" % (tag, j))
        for c in self.coupling:
            for s in c["sources"]:
                check(s not in coupled, "%s: `%s` depends on coupled `%s`" % (tag, c["joint"], s))
        # URDF mimics are couplings too (locked together with their sources, or moving)
        for j in rob.joints:
            if j["mimic"] and j["name"] not in self.locked:
                coupled.add(j["name"])
                check(j["mimic"] not in self.locked, "%s: `%s` mimics locked `%s`" % (tag, j["name"], j["mimic"]))
        self.independent = [n for n in order if n not in coupled]
        owner = {}
        for g, joints in v.get("groups", {}).items():
            for k, jn in enumerate(joints):
                where = "groups.%s[%d]" % (g, k)
                if not joint_ok(jn, where):
                    continue
                check(jn not in coupled, "%s: %s: `%s` is coupled; groups list independent joints" % (tag, where, jn))
                check(pos[jn] >= nb, "%s: %s: `%s` is a base coordinate" % (tag, where, jn))
                check(jn not in owner, "%s: %s: `%s` already in group `%s`" % (tag, where, jn, owner.get(jn)))
                owner[jn] = g
        self.poses = {}
        jtype = {j["name"]: j["type"] for j in rob.joints}
        for p, spec in v.get("poses", {}).items():
            known(spec, POSE, "poses.%s" % p, ("unit",))
            check(spec.get("unit") in ("deg", "rad"), "%s: poses.%s.unit must be deg or rad" % (tag, p))
            q = {}
            for jn, x in spec.get("joints", {}).items():
                if joint_ok(jn, "poses.%s.joints.%s" % (p, jn)):
                    check(jn not in coupled, "%s: poses.%s sets coupled joint `%s`" % (tag, p, jn))
                    deg = spec.get("unit") == "deg" and jtype[jn] in ("revolute", "continuous")
                    q[jn] = math.radians(x) if deg else x
            self.poses[p] = q

    def full(self, pose):
        """q_full = S q + q_offset as a name -> value map."""
        q = dict(self.poses[pose])
        for c in self.coupling:
            q[c["joint"]] = c.get("offset", 0.0) + sum(k * q.get(s, 0.0) for s, k in c["sources"].items())
        return q


def resolve_locks(spec, rob, base, tag):
    """joint -> value, by the rules of controller/src/lock.rs (fnmatch for the
    globs: the variants use only `*` and `?`): list form 0 clamped into the
    limits, table form the value; a locked mimic follows its source."""
    entries = [(p, None) for p in spec] if isinstance(spec, list) else list(spec.items())
    out = {}
    for pattern, value in entries:
        check(not any(fnmatch.fnmatchcase(b, pattern) for b in base),
              "%s: lock `%s` matches a base coordinate" % (tag, pattern))
        hits = [j for j in rob.joints if j["type"] != "fixed" and fnmatch.fnmatchcase(j["name"], pattern)]
        check(hits, "%s: lock `%s` matches no joint" % (tag, pattern))
        for j in hits:
            lo, hi = j["limit"] if j["limit"] and j["type"] != "continuous" else (-math.inf, math.inf)
            v = (lo if lo > 0 else hi if hi < 0 else 0.0) if value is None else value
            check(lo <= v <= hi, "%s: lock %s = %g outside [%g, %g]" % (tag, j["name"], v, lo, hi))
            check(out.get(j["name"], v) == v, "%s: %s locked at two values" % (tag, j["name"]))
            out[j["name"]] = v
    for j in rob.joints:
        if j["mimic"] and j["name"] in out:
            check(j["mimic"] in out, "%s: %s locked without its source %s" % (tag, j["name"], j["mimic"]))
            want = j["multiplier"] * out.get(j["mimic"], 0.0)
            check(abs(out[j["name"]] - want) < 1e-12, "%s: locked mimic %s at %g, its source puts it at %g"
                  % (tag, j["name"], out[j["name"]], want))
            out[j["name"]] = want
    return out


def load(name):
    """Print the model's name, load its URDF and variant, check its inertias
    and print its joint counts; returns (robot, variant, joint counts)."""
    print(name)
    rob = Robot(os.path.join(HERE, name + ".urdf"))
    var = Variant(os.path.join(HERE, name + ".toml"), rob)
    check_inertias(rob)
    c = joint_counts(rob)
    print("  joints: %s" % c)
    return rob, var, c


def print_order(rob, var):
    print("  full order (%d): %s" % (len(rob.moving), ", ".join(rob.moving)))
    dropped = [n for n in rob.moving if n not in var.independent]
    print("  independent (%d): full order without %s; base = %s"
          % (len(var.independent), dropped or "nothing", [b["joint"] for b in var.base]))


# ----------------------------------------------------------------------------
# justin
# ----------------------------------------------------------------------------
def mirrored(a, b):
    return max(abs(a[0] - b[0]), abs(a[1] + b[1]), abs(a[2] - b[2]))


def justin():
    rob, var, c = load("justin")
    check(c.get("revolute", 0) == 20 and c.get("fixed", 0) == 6 and len(c) == 2,
          "justin: expected 20 revolute + 6 fixed joints, found %s" % c)
    print_order(rob, var)
    check(len(var.independent) == 19 and rob.moving[:2] == ["base_roll", "base_pitch"],
          "justin: expected 19 independent coordinates with base_roll, base_pitch first")
    check(var.gravity == [0.0, 0.0, -9.81], "justin: gravity %s" % var.gravity)

    total = sum(l["mass"] for l in rob.links.values() if l)
    upper = total - rob.links["platform"]["mass"] - rob.links["base_roll_link"]["mass"]
    torso = sum(rob.links["torso_link_%d" % k]["mass"] for k in range(1, 5))
    arm = sum(rob.links["right_arm_link_%d" % k]["mass"] for k in range(1, 8))
    print("  mass: total %.3f kg; upper body %.3f kg (torso %.3f, each arm %.3f, hands 2 x %.1f, head %.1f)"
          % (total, upper, torso, arm, rob.links["right_hand"]["mass"], rob.links["head"]["mass"]))
    check(abs(total - 201.461) < 1e-9, "justin: total mass %.6f != 201.461" % total)

    ub_links = {n for n, l in rob.links.items() if l and n not in ("platform", "base_roll_link")}
    for pose in ("zero", "arms_extended_straight", "arms_extended"):
        q = var.full(pose)
        f = rob.fk(q)
        hr, hl = f["right_hand"][1], f["left_hand"][1]
        sr, sl = f["right_arm_mount"][1], f["left_arm_mount"][1]
        print("  pose %-22s hands R %s L %s; shoulders R %s L %s"
              % (pose + ":", fmtv(hr), fmtv(hl), fmtv(sr), fmtv(sl)))
        err = max(mirrored(hr, hl), mirrored(sr, sl))
        check(err < 1e-9, "justin %s: hands/shoulders not mirror images (max %.2e m)" % (pose, err))
        # rokin's left-arm CoMs against the mirror image of the right arm's
        pts = {n: cc for n, _, cc, _ in rob.mass_points(q)}
        com_err, com_k = max((mirrored(pts["right_arm_link_%d" % k], pts["left_arm_link_%d" % k]), k)
                             for k in range(1, 8))
        ub = rob.mass_points(q, ub_links)
        mub = sum(m for _, m, _, _ in ub)
        cub = [sum(m * cc[i] for _, m, cc, _ in ub) / mub for i in range(3)]
        print("  %24s mirror error hands/shoulders %.1e m; arm-link CoMs up to %.1e m (link %d, rokin data, "
              "not asserted); upper-body CoM %s" % ("", err, com_err, com_k, fmtv(cub)))
        if pose == "zero":
            check(abs(sr[1] + 0.256) < 1e-9 and abs(sr[0] - 0.088) < 1e-9,
                  "justin: shoulder at q = 0 is %s, expected x 0.088, y -0.256" % fmtv(sr, 6))
        if pose == "arms_extended_straight":
            check(abs(hr[1] + 1.164) < 5e-4, "justin: straight-arm tool y %.4f, reference -1.164" % hr[1])
        if pose == "arms_extended":
            check(mirrored(hr, [0.176, 1.156, 1.584]) < 5e-4,
                  "justin arms_extended: right hand %s, README says (0.176, -1.156, 1.584)" % fmtv(hr))

    # inertia about the floor pivot, arms_extended
    q = var.full("arms_extended")
    ub = rob.mass_points(q, ub_links)
    plat = rob.mass_points(q, {"platform"})
    roll_link = rob.mass_points(q, {"base_roll_link"})
    o = [0.0, 0.0, 0.0]
    Iub = [inertia_about_axis(ub, ax, o) for ax in ([1, 0, 0], [0, 1, 0])]
    Ipl = [inertia_about_axis(plat, ax, o) for ax in ([1, 0, 0], [0, 1, 0])]
    H = rob.H(q)
    print("  arms_extended, about the floor pivot: upper body roll %.2f, pitch %.2f kg m^2 "
          "(reference ~127, ~109); platform roll %.2f, pitch %.2f" % (Iub[0], Iub[1], Ipl[0], Ipl[1]))
    print("  base block of H (full, Jacobian): [[%.2f, %.2f], [%.2f, %.2f]] kg m^2"
          % (H[0][0], H[0][1], H[1][0], H[1][1]))
    # H_roll,roll also carries base_roll_link (1e-5 kg m^2); H_pitch,pitch does not
    e = max(abs(H[0][0] - Iub[0] - Ipl[0] - inertia_about_axis(roll_link, [1, 0, 0], o)), abs(H[1][1] - Iub[1] - Ipl[1]))
    check(e < 1e-9, "justin: H base diagonal differs from the pivot inertias by %.2e" % e)
    allp = rob.mass_points(q)
    M = sum(m for _, m, _, _ in allp)
    zc = sum(m * cc[2] for _, m, cc, _ in allp) / M
    mgh = M * 9.81 * zc
    print("  gravity destabilisation m g h = %.1f kg x 9.81 x %.4f m = %.0f Nm/rad" % (M, zc, mgh))
    for k, b in enumerate(var.base):
        I = H[k][k]
        keff = b["stiffness"] - mgh
        wn = math.sqrt(keff / I)
        zeta = b["damping"] / (2.0 * math.sqrt(keff * I))
        k3 = I * (2 * math.pi * 3.0) ** 2 + mgh
        d3 = 0.1 * 2.0 * math.sqrt((k3 - mgh) * I)
        print("  %-10s k %.3g d %.0f -> %.2f Hz, zeta %.3f (3 Hz, zeta 0.1 with this I would be k %.3g, d %.0f)"
              % (b["joint"], b["stiffness"], b["damping"], wn / (2 * math.pi), zeta, k3, d3))
        check(2.5 < wn / (2 * math.pi) < 3.5 and 0.05 <= zeta <= 0.15,
              "justin: %s frequency/damping outside 2.5-3.5 Hz / 0.05-0.15" % b["joint"])
    # torso cable: inertia about torso joint 4 of everything it carries
    t4 = rob.moving.index("torso_joint_4")
    i_rj2 = rob.moving.index("right_arm_joint_2")
    print("  arms_extended: inertia about right_arm_joint_2 %.2f kg m^2 (reference ~4.9)" % H[i_rj2][i_rj2])
    for pose in ("arms_extended", "zero"):
        I = rob.H(var.full(pose))[t4][t4]
        for c in var.coupling:
            if "cable" in c:
                kc, dc = c["cable"]["stiffness"], c["cable"]["damping"]
                print("  %s: about torso_joint_4 (chest + arms + hands + head) %.2f kg m^2 -> cable k %.3g d %.0f: "
                      "%.1f Hz, zeta %.2f (toml comment: ~10 kg m^2, ~16 Hz, zeta ~0.3)"
                      % (pose, I, kc, dc, math.sqrt(kc / I) / (2 * math.pi), dc / (2 * math.sqrt(kc * I))))


# ----------------------------------------------------------------------------
# planar2: closed form of models/README.md
# ----------------------------------------------------------------------------
PM, PC, PL, PI_ = (5.0, 2.0, 1.0), (0.2, 0.5, 0.4), (0.4, 1.0), (0.1, 2.0 / 12.0, 0.8 ** 2 / 12.0)


def planar_H(q):
    m0, m1, m2 = PM
    c0, c1, c2 = PC
    l0, l1 = PL
    I0, I1, I2 = PI_
    a, b, e = m1 * l0 * c1 + m2 * l0 * l1, m2 * l0 * c2, m2 * l1 * c2
    C1, C2, C12 = math.cos(q[1]), math.cos(q[2]), math.cos(q[1] + q[2])
    H22 = I2 + m2 * c2 ** 2
    H11 = I1 + m1 * c1 ** 2 + H22 + m2 * l1 ** 2 + 2 * e * C2
    H00 = I0 + m0 * c0 ** 2 + (m1 + m2) * l0 ** 2 + H11 + 2 * a * C1 + 2 * b * C12
    H01 = H11 + a * C1 + b * C12
    H12 = H22 + e * C2
    H02 = H12 + b * C12
    return [[H00, H01, H02], [H01, H11, H12], [H02, H12, H22]]


def planar_dH(q, k):
    m0, m1, m2 = PM
    c0, c1, c2 = PC
    l0, l1 = PL
    a, b, e = m1 * l0 * c1 + m2 * l0 * l1, m2 * l0 * c2, m2 * l1 * c2
    S1, S2, S12 = math.sin(q[1]), math.sin(q[2]), math.sin(q[1] + q[2])
    if k == 0:
        v = [0.0] * 6
    elif k == 1:
        v = [-2 * a * S1 - 2 * b * S12, -a * S1 - b * S12, -b * S12, 0.0, 0.0, 0.0]
    else:
        v = [-2 * e * S2 - 2 * b * S12, -2 * e * S2 - b * S12, -e * S2 - b * S12, -2 * e * S2, -e * S2, 0.0]
    return [[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]]


def christoffel_c(dH, qd):
    return [sum(0.5 * (dH[k][i][j] + dH[j][i][k] - dH[i][j][k]) * qd[j] * qd[k]
                for j in range(3) for k in range(3)) for i in range(3)]


def planar_g(q, g=9.81):
    m0, m1, m2 = PM
    c0, c1, c2 = PC
    l0, l1 = PL
    t = (q[0], q[0] + q[1], q[0] + q[1] + q[2])
    k2 = m2 * c2 * math.cos(t[2])
    k1 = (m1 * c1 + m2 * l1) * math.cos(t[1]) + k2
    k0 = (m0 * c0 + (m1 + m2) * l0) * math.cos(t[0]) + k1
    return [-g * k0, -g * k1, -g * k2]


def planar2():
    rob, var, c = load("planar2")
    check(c == {"revolute": 3}, "planar2: expected 3 revolute joints, found %s" % c)
    print_order(rob, var)
    for j in rob.joints:
        check(j["axis"] == [0.0, 1.0, 0.0], "planar2: joint %s axis %s, expected +y" % (j["name"], j["axis"]))
    L = rob.links
    got = ([L[n]["mass"] for n in ("base_link", "link1", "link2")],
           [L[n]["com"][0] for n in ("base_link", "link1", "link2")],
           [L[n]["I"][1][1] for n in ("base_link", "link1", "link2")])
    check(max(abs(x - y) for x, y in zip(got[0] + got[1] + got[2], PM + PC + PI_)) < 1e-11,
          "planar2: URDF masses/CoMs/Iyy %s differ from the closed form's %s" % (got, (PM, PC, PI_)))
    rnd = random.Random(1)
    eH = eg = ec = 0.0
    gvec = var.gravity
    for _ in range(50):
        q = [rnd.uniform(-3, 3) for _ in range(3)]
        qd = [rnd.uniform(-2, 2) for _ in range(3)]
        qm = dict(zip(rob.moving, q))
        Hn = rob.H(qm)
        eH = max(eH, max(abs(Hn[i][j] - planar_H(q)[i][j]) for i in range(3) for j in range(3)))
        eg = max(eg, max(abs(x - y) for x, y in zip(rob.gravity(qm, gvec), planar_g(q))))
        # c from the closed-form dH against c from a central difference of the URDF's H
        h = 1e-5
        dHn = []
        for k in range(3):
            qp, qn = list(q), list(q)
            qp[k] += h
            qn[k] -= h
            Hp, Hm = rob.H(dict(zip(rob.moving, qp))), rob.H(dict(zip(rob.moving, qn)))
            dHn.append([[(Hp[i][j] - Hm[i][j]) / (2 * h) for j in range(3)] for i in range(3)])
        cn = christoffel_c(dHn, qd)
        cc = christoffel_c([planar_dH(q, k) for k in range(3)], qd)
        ec = max(ec, max(abs(x - y) for x, y in zip(cn, cc)))
    print("  closed form vs URDF (50 random states): max |dH| %.1e, |dg| %.1e, |dc| %.1e (c by finite "
          "differences, h = 1e-5)" % (eH, eg, ec))
    check(eH < 1e-11 and eg < 1e-11 and ec < 1e-6, "planar2: closed form and URDF disagree")
    b = var.base[0]
    print("  base spring k %.0f Nm/rad, d %.0f Nm s/rad; total mass %.1f kg"
          % (b["stiffness"], b["damping"], sum(l["mass"] for l in L.values() if l)))


# ----------------------------------------------------------------------------
# ets7
# ----------------------------------------------------------------------------
def ets7():
    rob, var, c = load("ets7")
    check(c == {"prismatic": 3, "revolute": 9, "fixed": 1}, "ets7: expected 3 prismatic + 9 revolute + 1 fixed")
    print_order(rob, var)
    check(len(var.base) == 6 and all(b["stiffness"] == 0.0 and b["damping"] == 0.0 for b in var.base),
          "ets7: expected 6 free base coordinates (stiffness = damping = 0)")
    check(var.gravity == [0.0, 0.0, 0.0], "ets7: gravity must be zero")
    masses = [rob.links["arm_link_%d" % k]["mass"] for k in range(1, 7)]
    check(masses == [35.0, 22.5, 21.9, 16.5, 26.0, 18.5], "ets7: link masses %s" % masses)
    tiny = sum(l["mass"] for n, l in rob.links.items() if l and n.startswith("float_"))
    sat = rob.links["satellite"]
    print("  mass: satellite %.0f kg, arm %.1f kg, float links %.0e kg; satellite principal moments %s kg m^2"
          % (sat["mass"], sum(masses), tiny, fmtv(sym_eigenvalues(sat["I"]), 2)))
    for pose in var.poses:
        f = rob.fk(var.full(pose))
        print("  pose %-6s end effector %s m (satellite frame = world at q = 0)" % (pose + ":", fmtv(f["end_effector"][1])))


# ----------------------------------------------------------------------------
# testbot: a URDF as a user brings it, on declared base coordinates
# ----------------------------------------------------------------------------
ROUNDOFF = 1e-4   # controller/src/inertia_check.rs


def testbot_inertias(rob):
    """Every link physical, except what the loader must accept: point masses
    (zero inertia) only on fixed-joint leaves, and round-off (a slightly
    negative principal moment) small against the body it is fixed to."""
    fixed_child = {j["child"]: j for j in rob.joints if j["type"] == "fixed"}
    parents = {j["parent"] for j in rob.joints}
    points, roundoff = [], []
    for name, l in rob.links.items():
        if l is None:
            continue
        ev = sym_eigenvalues(l["I"])
        if max(abs(x) for x in ev) == 0.0:
            points.append(name)
            check(l["mass"] > 0 and name in fixed_child and name not in parents,
                  "testbot: point mass %s is not a massive fixed leaf" % name)
        elif ev[0] < 0.0:
            owner = rob.links[fixed_child[name]["parent"]] if name in fixed_child else l
            rel = -ev[0] / sym_eigenvalues(owner["I"])[2]
            roundoff.append((name, ev, rel))
            check(name in fixed_child and rel <= ROUNDOFF,
                  "testbot: %s eigenvalue %g is %.2e of its body, beyond round-off" % (name, ev[0], rel))
        else:
            check(ev[0] > 0.0 and ev[0] + ev[1] >= ev[2] * (1 - 1e-9),
                  "testbot: link %s principal moments %s not physical" % (name, ev))
    print("  inertias: %d links; point masses on fixed leaves: %s; round-off: %s"
          % (sum(1 for l in rob.links.values() if l), ", ".join(points),
             ", ".join("%s (%.3g, %.3g, %.3g) kg m^2 (%.1e of its body's largest)" % ((n,) + tuple(e) + (r,))
                       for n, e, r in roundoff)))
    check(len(points) >= 3 and len(roundoff) == 1, "testbot: expected point masses and one round-off link")


def testbot_visuals(path):
    root = ET.parse(path).getroot()
    tex = [t for t in root.iter("texture") if t.get("filename") is None]
    meshes = sorted({m.get("filename") for m in root.iter("mesh")})
    missing = [m for m in meshes if not os.path.exists(os.path.join(HERE, m.replace("package://", "")))]
    print("  visual-only: %d <texture/> without filename, %d meshes referenced, %d of them missing"
          % (len(tex), len(meshes), len(missing)))
    check(tex and missing == meshes and meshes, "testbot: expected a bare <texture/> and only missing meshes")


def testbot_spring_frequency(rob, var):
    """Inertia of everything about each declared base axis through its pivot
    (locked joints at their values), m g h, and the frequency the variant's
    spring gives (3 Hz, zeta 0.1 intended)."""
    q = dict(var.locked)
    pts = rob.mass_points(q)
    M = sum(m for _, m, _, _ in pts)
    for b in var.declared:
        pivot = b.get("pivot", [0.0, 0.0, 0.0])
        I = inertia_about_axis(pts, b["axis"], pivot)
        zc = sum(m * (c[2] - pivot[2]) for _, m, c, _ in pts) / M
        keff = b["stiffness"] - M * 9.81 * zc
        wn = math.sqrt(keff / I)
        zeta = b["damping"] / (2 * math.sqrt(keff * I))
        print("  %-10s about the pivot %s: I %.2f kg m^2, m g h %.0f Nm/rad -> %.2f Hz, zeta %.3f"
              % (b["joint"], pivot, I, M * 9.81 * zc, wn / (2 * math.pi), zeta))
        check(2.5 < wn / (2 * math.pi) < 3.5 and 0.05 <= zeta <= 0.15,
              "testbot_spring: %s frequency/damping outside 2.5-3.5 Hz / 0.05-0.15" % b["joint"])


def testbot():
    print("testbot")
    tb = os.path.join(HERE, "testbot")
    rob = Robot(os.path.join(tb, "testbot.urdf"))
    c = joint_counts(rob)
    print("  joints: %s; %d moving; root link %s" % (c, len(rob.moving), rob.root))
    check(len(rob.moving) == 102 and c.get("continuous", 0) == 6 and c.get("prismatic", 0) == 2,
          "testbot: expected 102 moving joints with 6 continuous and 2 prismatic, found %s" % c)
    mimics = [j for j in rob.joints if j["mimic"]]
    check(len(mimics) == 10 and all(j["multiplier"] == 0.7 and j["mimic"] == j["name"][:-6] + "middle"
                                    for j in mimics), "testbot: distal joints must mimic the middle ones x 0.7")
    testbot_inertias(rob)
    testbot_visuals(os.path.join(tb, "testbot.urdf"))
    for name in ("spring", "floating"):
        var = Variant(os.path.join(tb, "testbot_%s.toml" % name), rob)
        print("  testbot_%s: %d locked, full order %d (%d declared base + %d joints), independent %d"
              % (name, len(var.locked), len(var.order), len(var.declared), len(var.order) - len(var.declared),
                 len(var.independent)))
        check(len(var.locked) == 67 and len(var.declared) == (2 if name == "spring" else 6)
              and len(var.independent) == len(var.order) - 1, "testbot_%s: counts" % name)
        if name == "spring":
            testbot_spring_frequency(rob, var)
        twin = Robot(os.path.join(tb, "testbot_%s_explicit.urdf" % name))
        tc = joint_counts(twin)
        check(twin.moving == var.order and tc["fixed"] == c["fixed"] + len(var.locked) + 1,
              "testbot_%s_explicit: its moving joints must be the variant's full order" % name)
    print("  explicit twins: moving joints = each variant's full order; locked joints and the base-to-pelvis "
          "joint fixed")


def main():
    check_generator(["justin", "planar2", "ets7", ("testbot", "testbot/testbot.urdf"),
                     ("testbot_spring_explicit", "testbot/testbot_spring_explicit.urdf"),
                     ("testbot_floating_explicit", "testbot/testbot_floating_explicit.urdf")])
    justin()
    planar2()
    ets7()
    testbot()
    if FAILURES:
        print("\n%d check(s) FAILED:" % len(FAILURES))
        for f in FAILURES:
            print("  - " + f)
        sys.exit(1)
    print("\nall checks passed")


if __name__ == "__main__":
    main()
