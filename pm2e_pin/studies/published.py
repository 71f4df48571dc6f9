"""What the thesis prints, in one place: matrices, joint values, minimum stiffnesses, thresholds,
resolutions and measurement plans (Hoevenaars 2016).

Each value is written as it is printed (text, so that its precision travels with it), with
the section it comes from. ``pm2e reproduce`` (:mod:`.reproduction`) and the tests compare the
package's results with these; nothing here is computed. Where the thesis prints a value that
the package does not reproduce, the documented reason is beside it (``DocumentedDifference``:
the value the package computes instead, to the digits that are asserted).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from decimal import Decimal

# ----------------------------------------------------------------------------- comparing


def printed_decimals(text: str) -> int:
    """How many decimals a printed number has (``0.18`` -> 2, ``1.9e2`` -> -1, ``212`` -> 0)."""
    return -Decimal(text).as_tuple().exponent


def agrees(value: float, text: str, zero_decimals: int | None = None) -> bool:
    """``value`` rounds to the printed ``text``: within half a unit of its last printed digit (at an
    exact tie, 110.5 printed as 111, either rounding is accepted). A printed ``0`` carries no digits
    of its own: in a matrix it is read to the matrix's finest printed precision (``zero_decimals``)."""
    decimals = printed_decimals(text)
    if zero_decimals is not None and Decimal(text) == 0:
        decimals = max(decimals, zero_decimals)
    half = 0.5 * 10.0 ** (-decimals)
    return abs(float(value) - float(Decimal(text))) <= half * (1 + 1e-9)


def parse_printed(text: str) -> list[list[str]]:
    return [row.split() for row in text.strip().splitlines()]


def finest_decimals(rows: list[list[str]]) -> int:
    """The most decimals any entry of a printed matrix has."""
    return max(max(printed_decimals(t), 0) for row in rows for t in row)


@dataclass(frozen=True)
class DocumentedDifference:
    """A printed value the package does not reproduce: what it computes instead (``value``, to
    ``decimals`` decimals) and why."""

    value: float
    decimals: int
    reason: str

    def holds(self, computed: float) -> bool:
        return round(float(computed), self.decimals) == round(self.value, self.decimals)


# ----------------------------------------------------------------------------- tables of poses

TABLE_3_1 = {  # Mechanism I, pose: theta [rad], p_x [m], p_y [m]
    "I-a": (0.0, 0.180, 0.147), "I-b": (0.0, 0.180, 0.180), "I-c": (0.0, 0.150, 0.150),
    "I-d": (math.pi / 4, 0.180, 0.140), "I-e": (-math.pi / 2, 0.200, 0.160),
    "I-f": (0.0, 0.210, 0.170), "I-g": (-math.pi / 4, 0.140, 0.140), "I-h": (0.0, 0.170, 0.190),
}
TABLE_3_2 = {"II-a": 0.197, "II-b": 0.170, "II-c": 0.180, "II-d": 0.190, "II-e": 0.210, "II-f": 0.220}  # p_z [m]
TABLE_5_1 = ["a0", "a1", "a2", "b0", "b1", "b2", "c0", "c1", "c2", "d0", "d1", "d2", "e0", "e1", "e2", "f0",
             "f1", "f2"]
TABLE_6_1 = ["III-a", "III-b", "III-c", "III-d", "III-e"]
TABLE_6_2 = ["IV-a", "IV-b", "IV-c", "IV-d", "IV-e", "IV-f"]

# ----------------------------------------------------------------------------- matrices


@dataclass(frozen=True)
class PrintedMatrix:
    """A stiffness matrix as printed, and the model, pose and options it is computed with."""

    item: str
    model: str  # file in models/
    pose: str
    loading: str
    text: str
    structural: bool = True
    moment_arm: str = "ee"
    frame: str = "ee"
    misprints: dict = field(default_factory=dict)  # (row, col) -> DocumentedDifference

    @property
    def rows(self) -> list[list[str]]:
        return parse_printed(self.text)

    @property
    def options(self) -> str:
        out = [f"--loading {self.loading}"]
        if not self.structural:
            out.append("--no-structural")
        if self.moment_arm != "ee":
            out.append(f"--moment-arm {self.moment_arm}")
        if self.frame != "ee":
            out.append(f"--frame {self.frame}")
        return " ".join(out)


EQ_3_29_MISPRINT = ("no single printed parameter explains it without breaking Eq. 3.30, which matches in "
                     "all 36 entries (THESIS-NOTES)")

MATRICES = (
    PrintedMatrix("Eq. 3.27", "mechanism_I.urdf", "I-a", "none", """
        0.02 1.83 0
        1.83 218  0
        0    0    125"""),
    PrintedMatrix("Eq. 3.28", "mechanism_I.urdf", "I-a", "thesis", """
        0.18 2.01 0
        2.01 246  0
        0    0    212"""),
    PrintedMatrix("Eq. 3.29", "mechanism_II.urdf", "II-a", "thesis", """
        0.01 0    0 0     0.88 0.71
        0    0.02 0 -1.77 0    0
        0    0    0 0     0    0
        0   -1.77 0 197   0    0
        0.88 0    0 0     98.5 78.9
        0.71 0    0 0     78.9 189""", structural=False, misprints={
        (4, 4): DocumentedDifference(98.447, 3, EQ_3_29_MISPRINT),
        (4, 5): DocumentedDifference(78.826, 3, EQ_3_29_MISPRINT),
        (5, 4): DocumentedDifference(78.826, 3, EQ_3_29_MISPRINT)}),
    PrintedMatrix("Eq. 3.30", "mechanism_II.urdf", "II-a", "thesis", """
        2.74 0     0     0     21.1 0.66
        0    1.38  -1.16 -11.8 0    0
        0    -1.16 5.77  13.0  0    0
        0    -11.8 13.0  296   0    0
        21.1 0     0     0     319  73.0
        0.66 0     0     0     73.0 175"""),
    PrintedMatrix("Eq. 4.32", "griffis_duffy_3rpr.urdf", "GD", "thesis", """
        757.5   -1029.2  838.0
        -1029.2 2533.6   301.3
        838.0   301.3    2795.3"""),
    PrintedMatrix("Eq. 4.33", "griffis_duffy_3rpr.urdf", "GD", "thesis", """
        47.0    13.3     143.8
        -1029.2 2533.6   301.3
        838.0   301.3    2795.3""", moment_arm="base"),
    PrintedMatrix("Eq. 4.34", "griffis_duffy_6ups.urdf", "GD", "thesis", """
        114 -29  -90  207  -581 467
        -29 170  -12  304  5    -837
        -90 -12  85   -240 517  -212
        207 304  -240 8000 521  7556
        -581 5   517  521  3932 521
        467 -837 -212 7556 521  15061"""),
    PrintedMatrix("Eq. 4.35", "griffis_duffy_6ups.urdf", "GD", "thesis", """
        21  -21  -15  207  -75  407
        -17 41   6    -202 5    -532
        -39 -3   33   -180 212  -212
        207 304  -240 8000 521  7556
        -581 5   517  521  3932 521
        467 -837 -212 7556 521  15061""", moment_arm="base"),
    PrintedMatrix("Eq. 6.34", "mechanism_III.urdf", "III-a", "thesis", """
        1  0    5   0 0   -5
        0  366  0   0 -85 0
        5  0    255 0 0   40
        0  0    0   0 0   0
        0  -85  0   0 366 0
        -5 0    40  0 0   255""", frame="measurement"),
    PrintedMatrix("Eq. 6.35", "mechanism_III.urdf", "III-a", "none", """
        0 0   0   0 0   0
        0 309 0   0 -88 0
        0 0   111 0 0   111
        0 0   0   0 0   0
        0 -88 0   0 309 0
        0 0   111 0 0   111""", frame="measurement"),
)


def matrix(item: str) -> PrintedMatrix:
    return next(m for m in MATRICES if m.item == item)


# ----------------------------------------------------------------------------- joint values

#: Sect. 4.3.1: Griffis-Duffy 3-RPR at GD, per leg (q_i1 [rad], q_i2 [m])
SECT_4_3_1_JOINTS = {"leg1": ("0.9273", "0.5000"), "leg2": ("0.9037", "0.5992"), "leg3": ("1.1323", "0.5199")}
#: Sect. 4.3.2: Griffis-Duffy 6-UPS at GD, per leg (q_i1 [rad], q_i2 [rad], q_i3 [m])
SECT_4_3_2_JOINTS = {
    "leg1": ("0.5201", "5.5021", "0.2278"), "leg2": ("0.8516", "5.3001", "0.1928"),
    "leg3": ("0.1419", "5.1427", "0.1815"), "leg4": ("5.8571", "5.3443", "0.2044"),
    "leg5": ("5.9760", "5.2291", "0.1380"), "leg6": ("0.3805", "5.4438", "0.1612"),
}
SECT_4_3_2_DOCUMENTED = {("leg2", 1): DocumentedDifference(
    5.30015, 5, "5.300150 lies 3e-7 rad past the rounding boundary: the thesis's 5.3001 is its truncation, or "
    "the rounding of a value from inputs it prints rounded (gamma = 0.9553 rad)")}

#: Table A.1: the base points B_i of Mechanism I [m] and |a_i| = 38 mm
TABLE_A_1_BASES = ((-0.0075, 0.1800), (0.1800, -0.0075), (0.3675, 0.1800))
TABLE_A_1_A = 0.038


def app_a_inverse_kinematics(theta: float, px: float, py: float) -> list[tuple[float, float, float]]:
    """App. A.1 with Table A.1: (q_i1, q_i2, q_i3) of each leg of Mechanism I at a pose."""
    a = TABLE_A_1_A
    A = [(px - a * math.cos(theta), py - a * math.sin(theta)),
         (px + a * math.sin(theta), py - a * math.cos(theta)),
         (px + a * math.cos(theta), py + a * math.sin(theta))]
    out = []
    for (ax, ay), (bx, by) in zip(A, TABLE_A_1_BASES):
        q1 = math.atan2(ay - by, ax - bx)
        q2 = math.hypot(ax - bx, ay - by)
        out.append((q1, q2, 2 * math.pi + theta - q1))
    return out


#: App. B: l_1, l_2, L_B, L_A, h_B, h_E of Mechanism II [m]
APP_B = {"l1": 0.135, "l2": 0.150, "L_B": 0.1875, "L_A": 0.030, "h_B": 0.024, "h_E": 0.047}


def app_b_joint_angles(p_z: float) -> tuple[float, float, float]:
    """App. B: q_i1, q_i2, q_i3 of Mechanism II at height p_z (the same for every leg)."""
    l1, l2 = APP_B["l1"], APP_B["l2"]
    BA = (APP_B["L_B"] - APP_B["L_A"], 0.0, p_z - APP_B["h_E"] - APP_B["h_B"])
    d = math.hypot(BA[0], BA[2])
    alpha = math.acos((l1 ** 2 - l2 ** 2 + d ** 2) / (2 * l1 * d))
    beta = math.atan(BA[2] / BA[0])
    q1 = math.pi + alpha + beta
    s = min(d / l2 * math.sin(alpha), 1.0)
    q2 = math.pi + math.asin(s) if d ** 2 <= l1 ** 2 + l2 ** 2 else 2 * math.pi - math.asin(s)
    return q1, q2, 3.5 * math.pi - q1 - q2


# ----------------------------------------------------------------------------- thresholds

#: Eqs. 3.20-3.21 (and 6.24-6.25, the same set-up): positioning resolution of the calipers and
#: the discrete rotation, resolution of the ATI Mini40 sensor
RESOLUTIONS = {"eps_dphi": 1 / 80, "eps_dp": 1 / 2000, "eps_m": 1 / 4000, "eps_f": 1 / 100}
RESOLUTION_UNITS = {"eps_dphi": "rad", "eps_dp": "m", "eps_m": "N m", "eps_f": "N"}


@dataclass(frozen=True)
class PrintedThresholds:
    """Minimum diagonal stiffnesses over a table of poses and the thresholds of Eqs. 3.24-3.25
    (6.31-6.32) as printed; ``None`` where the thesis prints nothing."""

    item: str
    equations: str
    model: str
    poses: tuple
    frame: str  # the frame of the K whose diagonal is searched (Ch. 3: E; Ch. 6: M_1, M_2)
    k_phi_min: str | None
    k_p_min: str | None
    dm: str | None
    df: str | None
    documented: dict = field(default_factory=dict)  # name -> DocumentedDifference


THRESHOLDS = (
    PrintedThresholds("Sect. 3.3.1", "Eqs. 3.24-3.25", "mechanism_I.urdf", tuple(TABLE_3_1), "ee",
                      "0.180", "1.9e2", "0.0027", "0.117", documented={
                          "k_phi_min": DocumentedDifference(0.1755, 4, "the minimum over Table 3.1 is at I-a, whose "
                                                            "K[rz,rz] Eq. 3.28 prints as 0.18; the printed "
                                                            "thresholds follow from the computed value")}),
    PrintedThresholds("Sect. 3.3.2", "Eqs. 3.24-3.25", "mechanism_II.urdf", tuple(TABLE_3_2), "ee",
                      "0.95", "76", "0.0124", "0.058", documented={
                          "k_p_min": DocumentedDifference(76.50, 2, "the thesis prints the truncation of 76.50; "
                                                          "the thresholds follow from either")}),
    PrintedThresholds("Sect. 6.4.1", "Eq. 6.32", "mechanism_III.urdf", tuple(TABLE_6_1), "measurement",
                      None, "2.5e2", None, "0.145"),
    PrintedThresholds("Sect. 6.4.2", "Eqs. 6.31-6.32", "mechanism_IV.urdf", tuple(TABLE_6_2), "measurement",
                      "1.04", "60", "0.0135", "0.050", documented={
                          "k_phi_min": DocumentedDifference(1.026, 3, "Mechanism IV's post length l_3 is not "
                                                            "printed; 42.5 mm (torque-free legs at a0) gives "
                                                            "1.026, THESIS-NOTES finds a longer post fits the "
                                                            "printed minima slightly better"),
                          "k_p_min": DocumentedDifference(60.5, 1, "as k_phi_min: the unprinted post length"),
                          "dm": DocumentedDifference(0.0133, 4, "follows from the computed k_phi_min")}),
)

# ----------------------------------------------------------------------------- measurement plans

#: Sects. 3.2.4 and 6.3.1: the poses and the displacements imposed at each, written as
#: ``pm2e simulate-measurements --displacements`` takes them (twists at the reference points, world
#: axes; ``about=midpoint``: the rotations turn about the axis through the middle of the two
#: end-effectors, Fig. 6.4)
MEASUREMENT_PLANS = {
    "mechanism_I": {"section": "Sect. 3.2.4", "poses": tuple(TABLE_3_1), "displacements": (
        "x=5mm", "y=5mm", "rz=0.125rad")},
    "mechanism_II": {"section": "Sect. 3.2.4", "poses": tuple(TABLE_3_2), "displacements": (
        "x=5mm", "y=5mm", "z=5mm", "rz=0.125rad")},
    "mechanism_III": {"section": "Sect. 6.3.1", "poses": tuple(TABLE_6_1), "displacements": (
        "e1.x=5mm", "e2.x=5mm", "e1.y=5mm", "e2.y=5mm")},
    "mechanism_IV": {"section": "Sect. 6.3.1", "poses": tuple(TABLE_6_2), "displacements": (
        "e1.x=-5mm,e2.x=5mm", "e1.z=5mm,e2.z=5mm", "e2.x=5mm", "e1.x=5mm,e2.x=5mm", "e2.y=5mm",
        "e1.y=5mm,e2.y=5mm", "e2.z=5mm", "e2.rz=0.125rad", "e1.rz=0.125rad,e2.rz=0.125rad,about=midpoint")},
}
#: Sect. 5.6.2: the static validation of Mechanism IV at Table 5.1, the sensors zeroed at a0
STATIC_PLANS = {"mechanism_IV": {"section": "Sect. 5.6.2", "poses": tuple(TABLE_5_1), "zero_pose": "a0"}}

# ----------------------------------------------------------------------------- measured results

#: what the thesis measured (not reproducible without its data; quoted in docs/validation.md)
MEASURED = {
    "Sect. 3.3.1": "21 of 72 elements removed; loading significantly better (Wilcoxon rank-sum, 5 %)",
    "Sect. 3.3.2": "53 of 144 elements removed; structural compliance significantly better (p < 1e-8)",
    "Sect. 6.4.1": "41 of 80 removed; median -36 % (unloaded), -19 % (loaded, IQR -37 % to -10 %), "
                   "differential calculation not significantly different from zero",
    "Sect. 6.4.2": "204 of 648 removed; DoFs median -7 % (IQR -18 % to +10 %), constrained +17 % "
                   "(IQR -48 % to +66 %)",
    "Table 5.2": "R^2 0.996 (f_x/z, DoFs), 0.962 (f_y, constrained), 0.876 (m, constrained)",
    "Table 6.3": "R^2 of the forces 0.77 (unloaded K), 0.97 (loaded K), 0.98 (differential calculation) in its "
                 "first row, printed 'I (f)': Mechanism III's forces, by the order of the table",
}
