"""Every claim of the article's sections 5-8 (and its conclusions), as data:
`CLAIMS` in reading order, `CLAIMS_BY_ID`, and the groups the report shows them in."""

from __future__ import annotations

from .. import presets as _presets
from .cases import Claim
from .checks import (_all_zones, _axial, _bilinear_zone_modes, _depends_on_L,
                     _f_independent_L, _f_proportional_L, _inertial_coupling,
                     _linear_frequencies, _never_zone, _periodic, _springs, _stable,
                     _stiffness_asymmetric, _transverse_exceeds_axial, _zone_threshold,
                     _zones_claim, _zones_independent)


G_MODEL, G12, G13, G17, G22, G26, G30, G_ALL = (
    "sec5-6", "fig12", "fig13-16", "fig17-20", "fig21-25", "fig26-29", "fig30-33", "all")
I, II, III, IV = 1, 2, 3, 4

#: every claim of the article's sections 5-8 (and its conclusions), in reading order
CLAIMS: list[Claim] = [
    Claim("sec5-depends-on-L", "§5 (Eqs. 18-24)", G_MODEL, "fig22",
          "Whatever the spring law, the system's response depends on the geometry L.",
          _depends_on_L, presets=("fig12", "fig13", "fig17", "fig22", "fig26", "fig30")),
    Claim("sec5-stiffness-asymmetric", "§5.3 (Eq. 22)", G_MODEL, "fig22",
          "With bilinear springs the stiffness matrix is asymmetric owing to k1 ≠ k2, and "
          "the equations are elastically coupled.", _stiffness_asymmetric("fig22")),
    Claim("sec6-linear-frequencies", "§6.1 (Eqs. 25-30)", G_MODEL, "fig12",
          "Linear springs: axial frequency ω1 = √(2a/m), transverse ω2 = √(2aL²/J), the "
          "axial and transverse motions independent.", _linear_frequencies("fig12")),
    Claim("sec6-inertial-coupling", "§6.2, §6.4 (Eqs. 31, 52)", G_MODEL, "fig17",
          "For the polynomial laws the equations in (δ1, δ2) are coupled inertially but not "
          "elastically; the mass matrix is diagonal, and the springs independent, exactly "
          "when mL² = J.", _inertial_coupling("fig17", "fig13"), presets=("fig17", "fig13")),
    Claim("sec6-bilinear-zone-modes", "§6.3 (Eqs. 34-48, Table 3)", G_MODEL, "fig22",
          "Bilinear springs: in zones I and III the axial and transverse vibrations are "
          "independent (ω1 = √(2k/m), ω2 = √(2L²k/J)); in zones II and IV they are coupled.",
          _bilinear_zone_modes("fig22")),
    Claim("sec6-bilinear-all-zones", "§6.3, §7.3", G_MODEL, "fig22",
          "With a bilinear load curve the system vibrates throughout the whole u-θ plane "
          "(all partitions).", _all_zones("fig22")),

    Claim("fig12-pure-rotation", "Fig. 12", G12, "fig12",
          "Linear springs: the transverse impact causes rotation only, no axial vibration.",
          _axial("fig12", article="absent")),

    Claim("fig13-axial-and-transverse", "Fig. 13", G13, "fig13",
          "Quadratic law, uncoupled (mL² = J): the impact causes axial as well as transverse "
          "vibration.", _axial("fig13", article="present"), formulations=True),
    Claim("fig13-zones", "Figs. 13-14", G13, "fig13",
          "The vibration is stable and always in zones I, II and IV.",
          _zones_claim("fig13", {I, II, IV}), formulations=True),
    Claim("fig15-zone-threshold", "Fig. 15", G13, "fig13",
          "Small impacts stay in zones II and IV; above about 1 rad/s the motion visits "
          "zones I, II and IV: the region depends on the initial conditions.",
          _zone_threshold("fig13", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig16-independent-springs", "Fig. 16", G13, "fig16",
          "Uncoupled: with only spring 1 set going, the two springs vibrate fully "
          "independently.", _springs("fig16", article="independent"), formulations=True),

    Claim("fig17-no-axial", "Fig. 17", G17, "fig17",
          "Quadratic law, coupled (mL² ≠ J): only transverse vibration, no axial vibration.",
          _axial("fig17", article="absent"), formulations=True),
    Claim("fig17-zones", "Figs. 17-18", G17, "fig17",
          "The system is always in zone II or IV.", _zones_claim("fig17", {II, IV}),
          formulations=True),
    Claim("fig19-zones-independent-of-impact", "Fig. 19", G17, "fig17",
          "Whatever the initial angular velocity the motion stays in zones II and IV: the "
          "region does not depend on the initial conditions.",
          _zones_independent("fig17", {II, IV}), formulations=True),
    Claim("fig20-coupled-springs", "Fig. 20", G17, "fig20",
          "Coupled: with only spring 1 set going, spring 1 makes spring 2 vibrate.",
          _springs("fig20", article="coupled"), formulations=True),

    Claim("fig22-axial-and-transverse", "Fig. 22", G22, "fig22",
          "Bilinear springs: the impact causes axial as well as transverse vibration.",
          _axial("fig22", article="present")),
    Claim("fig22-zones", "Figs. 22-23", G22, "fig22",
          "The motion is stable and always in zones I, II and IV.",
          _zones_claim("fig22", {I, II, IV}, scan_L=True)),
    Claim("fig24-never-zone-III", "Fig. 24", G22, "fig22",
          "The motion never enters zone III: a critical property of the bilinear system.",
          _never_zone("fig22", III)),
    Claim("fig25-f-proportional-L", "Fig. 25", G22, "fig22",
          "The transverse frequency increases in lockstep with L (L = 0.4-4 m).",
          _f_proportional_L("fig22")),
    Claim("fig25-axial-f-independent-L", "Fig. 25", G22, "fig22",
          "L has a negligible effect on the axial vibration frequency.",
          _f_independent_L("fig22")),

    Claim("fig26-no-axial", "Fig. 26", G26, "fig26",
          "Cubic law, uncoupled: only transverse vibration, no axial vibration.",
          _axial("fig26", article="absent"), formulations=True),
    Claim("fig26-zones", "Figs. 26-27", G26, "fig26",
          "The vibration is steady and always in zones II and IV.",
          _zones_claim("fig26", {II, IV}), formulations=True),
    Claim("fig28-zone-threshold", "Fig. 28", G26, "fig26",
          "Small impacts stay in zones II and IV; above about 1 rad/s the motion visits "
          "zones I, II and IV.",
          _zone_threshold("fig26", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig29-independent-springs", "Fig. 29", G26, "fig29",
          "Uncoupled: with only spring 1 set going, the springs vibrate independently.",
          _springs("fig29", article="independent"), formulations=True),

    Claim("fig30-axial-and-transverse", "Fig. 30", G30, "fig30",
          "Cubic law, coupled: axial as well as transverse vibration.",
          _axial("fig30", article="present"), formulations=True),
    Claim("fig30-zones", "Figs. 30-31", G30, "fig30",
          "The vibration is stable and always in zones I, II and IV.",
          _zones_claim("fig30", {I, II, IV}), formulations=True),
    Claim("fig32-zone-threshold", "Fig. 32", G30, "fig30",
          "Low impacts stay in zones II and IV; high impacts visit zones I, II and IV.",
          _zone_threshold("fig30", {II, IV}, {I, II, IV}, (0.5, 2.0)), formulations=True),
    Claim("fig33-coupled-springs", "Fig. 33", G30, "fig33",
          "Coupled: with only spring 1 set going, spring 1 makes spring 2 vibrate, stably.",
          _springs("fig33", article="coupled"), formulations=True),

    Claim("periodic", "Figs. 12-33, conclusion 2", G_ALL, "fig22",
          "Whatever the spring law, the motions are all periodic vibrations.", _periodic,
          presets=tuple(_presets.PRESETS), formulations=True),
    Claim("stable", "Figs. 12-33, conclusion 2", G_ALL, "fig22",
          "The phase diagrams show that every vibration state is stable.", _stable,
          presets=tuple(_presets.PRESETS)),
    Claim("sec8-transverse-exceeds-axial", "§8.2 (Fig. 36)", G_ALL, "fig22",
          "Under a transverse impact the model predicts coupled axial and transverse "
          "responses, the transverse amplitude the larger, as the test shows.",
          _transverse_exceeds_axial, presets=("fig13", "fig17", "fig22", "fig26", "fig30"),
          formulations=True),
]
CLAIMS_BY_ID = {c.id: c for c in CLAIMS}
