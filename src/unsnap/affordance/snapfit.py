"""Cantilever snap-fit mechanics: stiffness, strain, separation force, best pull direction,
and the quasi-static contact law that the simulation and the direction estimate share.

Pure math (numpy-free scalars); no MuJoCo. Angles [rad], lengths [m], forces [N].

Derivation (2-D, in the mate's (s, d) plane; s = separation axis, d = deflection axis)
--------------------------------------------------------------------------------------
Beam with root springs (Suri et al. 2000). A tip load P along d bends the beam by
P L^3 / (3 E I), shifts the root by P / k_t and turns it by P L / k_r, which moves the tip by
P L^2 / k_r. So the tip compliance is C = L^3/(3EI) + 1/k_t + L^2/k_r with I = b h^3 / 12,
and deflecting the tip by the undercut y takes P = y / C. Only the beam's own share bends the
material: y_beam = y / Q with the deflection magnification factor Q = C / (L^3/(3EI)) >= 1.
The root moment P L gives the outer-fibre strain eps = P L (h/2) / (E I) = 1.5 h y_beam / L^2.

Return face at angle alpha' to s; its normal on the hook n = (-sin a', cos a'), and the
hook slides outward along t = (cos a', sin a'). Sliding friction mu N acts along -t, so the
catch's total reaction leans by rho = atan(mu) from n: R = N' (-sin beta, cos beta) with the
wedge angle beta = alpha' + rho.

Straight pull, part held laterally (the classic case): the tip is in equilibrium under R and
the beam's restoring force -P d, the pull W' balances R's s component:
    N' cos beta = P,  W' = N' sin beta = P tan beta = P (mu + tan a') / (1 - mu tan a').
Pull at angle phi toward d, the pull acting on the hook (free lateral motion): three forces
F (cos phi, sin phi) + R - P d = 0 give N' = F cos phi / sin beta and
    F(phi) = P sin beta / cos(beta - phi),
smallest at phi* = beta with F_min = P sin beta; F(90 deg) = P (pure deflection). With
beta >= 90 deg the face cannot be climbed by pulling (self-locking): F(phi) is finite only
for phi > beta - 90 deg and smallest at phi* = 90 deg.

Both cases are ends of one family. Split the compliance C = C_g + C_b: C_g lets the hook
part's own lateral motion at the mate deflect the hook (the flexible base seen from the
rigid part), C_b is deflection the catch must cam. With the coupling psi = C_g / C in
[0, 1], the same force balance gives
    F(phi) = P / (psi sin phi + cot beta cos phi)          (face in contact, cos phi >= 0)
    F(phi) = P / (psi sin phi)                             (phi > 90 deg, no face contact)
psi = 1 is the diagonal case above (F_min at phi* = min(beta, 90 deg)); psi = 0 is a part
held laterally, F = W' / cos phi, best straight (phi* = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

from unsnap.assembly.materials import DEFAULT_LOSS_FACTOR
from unsnap.compiled import compiled

if TYPE_CHECKING:
    from unsnap.assembly.model import SnapFitMate

HALF_PI = 0.5 * math.pi

# ----------------------------------------------------------------- closed forms


def second_moment(width: float, thickness: float) -> float:
    """I = b h^3 / 12 [m^4] of a rectangular beam section."""
    return width * thickness**3 / 12.0


def beam_compliance(length: float, youngs_modulus: float, second_moment_: float) -> float:
    """Tip compliance of the clamped beam alone, L^3 / (3 E I) [m/N]."""
    return length**3 / (3.0 * youngs_modulus * second_moment_)


def tip_compliance(
    length: float,
    youngs_modulus: float,
    second_moment_: float,
    k_t: float = math.inf,
    k_r: float = math.inf,
) -> float:
    """C = L^3/(3EI) + 1/k_t + L^2/k_r [m/N]; k_t [N/m], k_r [N m/rad], inf = rigid."""
    return beam_compliance(length, youngs_modulus, second_moment_) + 1.0 / k_t + length**2 / k_r


def root_strain(thickness: float, beam_deflection: float, length: float) -> float:
    """Outer-fibre strain at the root, 1.5 h y_beam / L^2 [-]."""
    return 1.5 * thickness * beam_deflection / length**2


_root_strain = compiled(root_strain)  # for the compiled contact law


def friction_angle(mu: float) -> float:
    """rho = atan(mu) [rad]."""
    return math.atan(mu)


def wedge_angle(mu: float, return_angle: float) -> float:
    """beta = alpha' + rho [rad]: the friction-tilted reaction of the catch makes this angle
    with the deflection axis d."""
    return return_angle + friction_angle(mu)


def is_self_locking(mu: float, return_angle: float) -> bool:
    """alpha' + rho >= 90 deg: pulling cannot cam the hook out; it must be deflected."""
    return wedge_angle(mu, return_angle) >= HALF_PI - 1e-12


def straight_pull_force(P: float, mu: float, return_angle: float) -> float:
    """W' = P (mu + tan a') / (1 - mu tan a') [N], inf when self-locking."""
    den = 1.0 - mu * math.tan(return_angle)
    if den <= 1e-12:
        return math.inf
    return P * (mu + math.tan(return_angle)) / den


def mating_force(P: float, mu: float, entry_angle: float) -> float:
    """Insertion force over the lead-in face, the same law with alpha [N]."""
    return straight_pull_force(P, mu, entry_angle)


def _check_coupling(coupling: float) -> float:
    c = float(coupling)
    if not (0.0 <= c <= 1.0) or math.isnan(c):
        raise ValueError(f"coupling must lie in [0, 1], got {coupling!r}")
    return c


def pull_force(
    P: float, mu: float, return_angle: float, phi: float, coupling: float = 1.0
) -> float:
    """Peak force [N] of a pull at angle `phi` [rad] from s toward d (see module docstring).

    coupling psi in [0, 1]: 1 = the pull reaches the hook laterally (diagonal case,
    P sin beta / cos(beta - phi)); 0 = the part is held laterally (W' / cos phi).
    Returns inf where the pull cannot release the hook."""
    psi = _check_coupling(coupling)
    beta = wedge_angle(mu, return_angle)
    cot_b = math.cos(beta) / math.sin(beta)
    # with cos(phi) < 0 the pull leaves the face: only the lateral path is left
    g = psi * math.sin(phi) + (cot_b * math.cos(phi) if math.cos(phi) >= 0.0 else 0.0)
    return P / g if g > 1e-12 else math.inf


def best_pull_angle(mu: float, return_angle: float, coupling: float = 1.0) -> float:
    """phi* [rad] minimising `pull_force`: atan(psi tan beta), at most 90 deg.

    For psi = 1 this is min(alpha' + rho, 90 deg)."""
    psi = _check_coupling(coupling)
    beta = wedge_angle(mu, return_angle)
    if beta >= HALF_PI:
        return HALF_PI
    return math.atan(psi * math.tan(beta))


def min_pull_force(P: float, mu: float, return_angle: float, coupling: float = 1.0) -> float:
    """F(phi*) [N]: P / sqrt(psi^2 + cot^2 beta), or P / psi when self-locking."""
    return pull_force(P, mu, return_angle, best_pull_angle(mu, return_angle, coupling), coupling)


# ----------------------------------------------------------------- one hook, all numbers


@dataclass(frozen=True)
class SnapFitMechanics:
    """The numbers of one cantilever hook. Lengths [m], angles [rad], E [Pa], k_t, k_a [N/m],
    k_r [N m/rad]; inf stiffness = rigid root; loss_factor: the material's tan delta [-]
    (the beam's own damping; the quasi-static law does not use it)."""

    length: float
    thickness: float
    width: float
    undercut: float
    entry_angle: float
    return_angle: float
    youngs_modulus: float
    permissible_strain: float
    mu: float
    k_t: float = math.inf
    k_a: float = math.inf
    k_r: float = math.inf
    loss_factor: float = DEFAULT_LOSS_FACTOR

    @classmethod
    def from_mate(cls, mate: SnapFitMate) -> SnapFitMechanics:
        m = mate.material
        return cls(
            length=mate.length,
            thickness=mate.thickness,
            width=mate.width,
            undercut=mate.undercut,
            entry_angle=mate.entry_angle,
            return_angle=mate.return_angle,
            youngs_modulus=m.youngs_modulus,
            permissible_strain=m.permissible_strain,
            mu=m.friction,
            k_t=mate.root.k_t,
            k_a=mate.root.k_a,
            k_r=mate.root.k_r,
            loss_factor=m.loss_factor,
        )

    @cached_property
    def second_moment(self) -> float:
        """I [m^4]."""
        return second_moment(self.width, self.thickness)

    @cached_property
    def beam_compliance(self) -> float:
        """L^3 / (3 E I) [m/N]."""
        return beam_compliance(self.length, self.youngs_modulus, self.second_moment)

    @cached_property
    def compliance(self) -> float:
        """Tip compliance C with the root springs [m/N]."""
        return tip_compliance(
            self.length, self.youngs_modulus, self.second_moment, self.k_t, self.k_r
        )

    @cached_property
    def magnification(self) -> float:
        """Deflection magnification factor Q = C / (L^3/(3EI)) >= 1 [-]."""
        return self.compliance / self.beam_compliance

    @cached_property
    def deflection_force(self) -> float:
        """P = y / C [N]."""
        return self.undercut / self.compliance

    def strain_at(self, deflection: float) -> float:
        """Root strain [-] when the tip is deflected by `deflection` [m] (beam share y/Q)."""
        return root_strain(self.thickness, deflection / self.magnification, self.length)

    @cached_property
    def strain_at_release(self) -> float:
        """Root strain at full deflection (tip deflected by the undercut) [-]."""
        return self.strain_at(self.undercut)

    @cached_property
    def damaged_at_release(self) -> bool:
        """The hook breaks before it clears: strain at full deflection > permissible."""
        return self.strain_at_release > self.permissible_strain

    @cached_property
    def deflection_at_permissible_strain(self) -> float:
        """Tip deflection [m] at which the root reaches the permissible strain."""
        return (
            self.permissible_strain * self.length**2 * self.magnification / (1.5 * self.thickness)
        )

    @cached_property
    def friction_angle(self) -> float:
        return friction_angle(self.mu)

    @cached_property
    def wedge_angle(self) -> float:
        """beta = alpha' + rho [rad]."""
        return wedge_angle(self.mu, self.return_angle)

    @cached_property
    def self_locking(self) -> bool:
        return is_self_locking(self.mu, self.return_angle)

    @cached_property
    def straight_pull_force(self) -> float:
        """W' [N]."""
        return straight_pull_force(self.deflection_force, self.mu, self.return_angle)

    @cached_property
    def mating_force(self) -> float:
        """Insertion force [N]."""
        return mating_force(self.deflection_force, self.mu, self.entry_angle)

    def pull_force(self, phi: float, coupling: float = 1.0) -> float:
        """Peak pull force [N] at angle phi [rad] toward the release direction."""
        return pull_force(self.deflection_force, self.mu, self.return_angle, phi, coupling)

    def best_pull_angle(self, coupling: float = 1.0) -> float:
        """phi* [rad]."""
        return best_pull_angle(self.mu, self.return_angle, coupling)

    def min_pull_force(self, coupling: float = 1.0) -> float:
        """F(phi*) [N]."""
        return min_pull_force(self.deflection_force, self.mu, self.return_angle, coupling)

    @cached_property
    def sin_return(self) -> float:
        return math.sin(self.return_angle)

    @cached_property
    def cos_return(self) -> float:
        return math.cos(self.return_angle)

    @cached_property
    def axial_travel_factor(self) -> float:
        """Tip travel along s per unit travel of the part while cammed (<= 1): the axial root
        spring k_a stretches by the hook's tension, T = (delta / C) tan beta."""
        if self.self_locking or math.isinf(self.k_a):
            return 1.0
        return 1.0 / (
            1.0
            + math.tan(self.return_angle)
            * math.tan(self.wedge_angle)
            / (self.compliance * self.k_a)
        )

    @cached_property
    def law_numbers(self) -> LawNumbers:
        """What the contact law (`mate_force_local`) reads of this hook, as plain numbers."""
        return LawNumbers(
            self.compliance,
            self.sin_return,
            self.cos_return,
            self.mu,
            self.undercut,
            self.self_locking,
            self.axial_travel_factor,
            self.k_a,
            self.thickness,
            self.length,
            self.magnification,
        )


# ----------------------------------------------------------------- contact law


class LocalMateForce(NamedTuple):
    """Force the catch applies to the hook part at the load point, in the mate's frame.
    (A named tuple: the simulation builds one per hook and physics step.)

    f_s, f_d, f_w: components along s, d and s x d [N] (the catch part gets the opposite).
    deflection: elastic tip deflection e [m]; strain: root strain at e [-].
    released: the tip has cleared the undercut at this displacement.
    normal: return-face normal force [N] (0 out of contact).
    friction: friction along the face tangent t [N], + pushes the tip outward.
    tangential: the face-tangent coordinate the friction acts along [m].
    """

    f_s: float
    f_d: float
    deflection: float
    strain: float
    released: bool
    normal: float = 0.0
    friction: float = 0.0
    tangential: float = 0.0
    f_w: float = 0.0

    def next_anchor(self, friction_stiffness: float) -> float:
        """Where the stick-slip friction's anchor moves after this step [m]."""
        if friction_stiffness <= 0.0:
            return self.tangential
        return self.tangential + self.friction / friction_stiffness


class LawNumbers(NamedTuple):
    """The numbers of one hook that the contact law reads (`SnapFitMechanics.law_numbers`),
    in the order `mate_force_core` takes them: C [m/N], sin and cos of alpha' [-], mu [-],
    the undercut y [m], self-locking, the axial travel factor [-], k_a [N/m], h and L [m]
    and the deflection magnification Q [-]."""

    compliance: float
    sin_return: float
    cos_return: float
    mu: float
    undercut: float
    self_locking: bool
    axial_travel_factor: float
    k_a: float
    thickness: float
    length: float
    magnification: float


def mate_force_local(
    mech: SnapFitMechanics,
    u_s: float,
    u_d: float,
    *,
    guided: bool,
    stiffness: float,
    friction_anchor: float | None = None,
    friction_stiffness: float = 0.0,
    u_w: float = 0.0,
    side_play: float = math.inf,
) -> LocalMateForce:
    """Quasi-static force of one engaged hook on its part [N] (see module docstring).

    u_s, u_d: displacement of the hook part's load point relative to its assembled place,
        along s and d, measured in the catch part's frame [m].
    guided: the part is held laterally at the mate (coupling 0): a stiff guide resists u_d
        and the tip deflection is cammed from u_s. Otherwise (coupling 1) the part's own
        lateral motion u_d deflects the hook (spring 1/C outward, stiff inward) and the
        return face is a stiff one-sided contact.
    stiffness: penalty stiffness [N/m] of the seat (u_s < 0), guide, inward stop and face.
    friction_anchor, friction_stiffness: elasto-plastic (stick-slip) friction: the face
        friction is -friction_stiffness (tangential - friction_anchor) [N], clipped to the
        Coulomb bounds; the caller moves the anchor to `tangential + friction /
        friction_stiffness` after each call (`LocalMateForce.next_anchor`). None means
        sliding outward, as in a monotone pull.
    u_w, side_play: displacement along s x d [m] and the play the catch's window leaves
        the lip that way [m]; beyond it a stiff side stop acts.

    Beyond the undercut (`released`) the caller should stop applying the law.
    The law itself is `mate_force_core` (compiled; the simulation calls it per hook)."""
    return LocalMateForce._make(
        mate_force_core(
            *mech.law_numbers,
            float(u_s),
            float(u_d),
            bool(guided),
            float(stiffness),
            friction_anchor is not None,
            0.0 if friction_anchor is None else float(friction_anchor),
            float(friction_stiffness),
            float(u_w),
            float(side_play),
        )
    )


@compiled
def mate_force_core(
    C: float,
    sa: float,
    ca: float,
    mu: float,
    undercut: float,
    self_locking: bool,
    axial_travel_factor: float,
    k_a: float,
    thickness: float,
    length: float,
    magnification: float,
    u_s: float,
    u_d: float,
    guided: bool,
    stiffness: float,
    anchored: bool,
    friction_anchor: float,
    friction_stiffness: float,
    u_w: float,
    side_play: float,
) -> tuple[float, float, float, float, bool, float, float, float, float]:
    """`mate_force_local` on plain numbers: the hook's `LawNumbers`, then the arguments of
    `mate_force_local` (anchored: a friction anchor is given). Returns the fields of
    `LocalMateForce` in order."""
    f_s = -stiffness * u_s if u_s < 0.0 else 0.0
    over = abs(u_w) - side_play
    f_w = -math.copysign(stiffness * over, u_w) if over > 0.0 else 0.0
    if guided:
        f_d = -stiffness * u_d
        u_tip = max(u_s, 0.0) * axial_travel_factor
        tangential = u_tip / ca
        if self_locking:
            # the face cannot be climbed by pulling: the tip sticks, a stiff stop in s
            f_s += -stiffness * u_tip
            return (f_s, f_d, 0.0, 0.0, False, 0.0, 0.0, tangential, f_w)
        lift = u_tip * sa / ca
        delta = min(lift, undercut)
        released = lift >= undercut
        Q = delta / C  # lateral load the beam puts on the tip
        up = mu * Q / (ca - mu * sa)  # Coulomb bound, sliding outward
        down = mu * Q / (ca + mu * sa)  # sliding inward
        f = (
            min(max(-friction_stiffness * (tangential - friction_anchor), -up), down)
            if anchored
            else -up
        )
        N = (Q - f * sa) / ca
        f_s += -N * sa + f * ca
        f_d += N * ca + f * sa
        strain = _root_strain(thickness, delta / magnification, length)
        return (f_s, f_d, delta, strain, released, N, f, tangential, f_w)

    # free: the part's lateral motion deflects the hook
    if u_d >= 0.0:
        f_d = -u_d / C
        e = u_d
    else:
        f_d = -stiffness * u_d
        e = 0.0
    released = u_d >= undercut
    tangential = u_s * ca + u_d * sa
    N = 0.0
    f = 0.0
    # depth behind the return face (d = s tan a' through the assembled point); below the
    # catch's floor (u_d < 0) the floor stop acts instead, so only u_d >= 0 counts here,
    # which keeps the force continuous at the face's foot
    pen = sa * u_s - ca * max(u_d, 0.0)
    if u_s > 0.0 and pen > 0.0 and not released:
        k_face = 1.0 / (1.0 / stiffness + 1.0 / k_a)
        N = k_face * pen
        bound = mu * N
        f = (
            min(max(-friction_stiffness * (tangential - friction_anchor), -bound), bound)
            if anchored
            else -bound
        )
        f_s += -N * sa + f * ca
        f_d += N * ca + f * sa
    strain = _root_strain(thickness, e / magnification, length)
    return (f_s, f_d, e, strain, released, N, f, tangential, f_w)
