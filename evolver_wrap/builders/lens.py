"""The lens scene: a bubble on the wall y = 0 of the channel, dry or wet.

The lens sits on y=0 centred on x=0 with its triple junction J at (0, h0); the spanning
film runs from J up to the far wall; the driving bubble is closed upstream by a fixed
vertical edge at x = -``upstream_length``.

The dry starting shape is the exact static lens (two circular arcs of radius 2h/sqrt(3) with
centres on the wall, meeting the vertical spanning film at 120 degrees). The wet one
decorates each vertex with a Plateau border of the ideal (zero contact angle) shape; in both
cases Evolver's minimisation then finds the equilibrium at the prescribed areas. These
meshes are the ones the package has always built (same vertices, edges and numbering), so
lens results do not depend on the topology layer.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import (
    APEX,
    BOTTOM,
    JUNCTION,
    NO_REGION,
    TOP,
    WALL_BORDER_COEFF,
    WALL_CONTACT,
    Mesh,
    arc,
    border_radius,
    border_tension,
    closing_walls,
    line,
    segments,
    set_area_as_built,
    static_height,
)
from ..topology import OUTSIDE, Film, LensTest, Observable, Region, Topology
from .common import channel_observables, corners_of, segment_target

# Regions of the lens scene (Evolver body ids; 0 is the downstream gas).
DRIVING, LENS = 1, 2

DRY_FILMS = (
    Film(1, "spanning", DRIVING, OUTSIDE),
    Film(2, "upstream", DRIVING, LENS),
    Film(3, "downstream", OUTSIDE, LENS),
)


def dry_lens_mesh(area: float, width: float, segment: float,
                  upstream_length: float = 1.0) -> tuple[Mesh, list[Film], list[Region]]:
    """Mesh of the static dry lens with segments of about ``segment`` length.

    Films: 1 spanning (J -> far wall, driving bubble on its left), 2 upstream lens film
    (foot A -> J, driving bubble left, lens right), 3 downstream lens film (J -> foot B,
    downstream gas left, lens right).
    """
    h = static_height(area)
    radius = 2.0 * h / math.sqrt(3.0)
    foot = h / math.sqrt(3.0)  # feet at x = -foot (A) and x = +foot (B)
    m = Mesh()
    span, up, down = DRY_FILMS
    j = m.add_vertex(0.0, h, JUNCTION)
    # wall contacts: the film leaves the wall at 90 degrees (wpsi: angle of its tangent)
    t = m.add_vertex(0.0, width, WALL_CONTACT, constraint=TOP, wpsi=-math.pi / 2)
    a = m.add_vertex(-foot, 0.0, WALL_CONTACT, constraint=BOTTOM, wpsi=math.pi / 2)
    b = m.add_vertex(foot, 0.0, WALL_CONTACT, constraint=BOTTOM, wpsi=math.pi / 2)
    n_arc = segments(radius * math.pi / 3.0, segment)
    m.add_curve(line(np.array([0.0, h]), np.array([0.0, width]), segment), j, t, DRIVING,
                OUTSIDE, film=span)
    m.add_curve(arc((foot, 0.0), radius, math.pi, 2 * math.pi / 3, n_arc), a, j, DRIVING,
                LENS, film=up)
    m.add_curve(arc((-foot, 0.0), radius, math.pi / 3, 0.0, n_arc), j, b, OUTSIDE, LENS,
                film=down)
    m.add_curve(np.array([m.xy(a), m.xy(b)]), a, b, LENS, NO_REGION, constraint=BOTTOM)
    closing_walls(m, -upstream_length, width, a, t, DRIVING)
    m.close_regions({DRIVING: 0.0, LENS: area})
    set_area_as_built(m, DRIVING)
    return m, list(DRY_FILMS), []


def wet_lens_mesh(area: float, width: float, segment: float, area_ratio: float,
                  contact_angle: float, upstream_length: float = 1.0
                  ) -> tuple[Mesh, list[Film], list[Region]]:
    """Mesh of the wet lens: a bulk Plateau border at the junction and a wall border at
    each of the three wall contacts, every border of the ideal shape for radius r with
    bulk area ``area_ratio * area`` (wall borders then have area (4 - pi)/2 r^2).

    Curves 1-3 are the films as in the dry lens, now ending at border corners (kind 1 at
    the bulk border, kind 4 at a wall border's apex). Curves 4-12 are border interfaces of
    tension gamma_PB, each with its border on the left; wall corners (kind 2) carry
    ``wpsi``, the angle its interface must leave the wall at: theta (bottom wall, upstream
    corner), pi - theta (bottom, downstream), -theta and theta - pi (top).
    """
    h = static_height(area)
    radius = 2.0 * h / math.sqrt(3.0)
    foot = h / math.sqrt(3.0)
    r = border_radius(area_ratio, area)
    gpb = border_tension(contact_angle)
    if r > 0.8 * foot or h + r / math.sqrt(3.0) > width - 1.5 * r:
        raise ValueError(f"Plateau borders of radius {r:.3g} do not fit the lens")
    bulk, top, upb, downb = 3, 4, 5, 6
    films = list(DRY_FILMS) + [
        Film(4, "bulk_outside", bulk, OUTSIDE, gpb, "interface"),
        Film(5, "bulk_driving", bulk, DRIVING, gpb, "interface"),
        Film(6, "bulk_lens", bulk, LENS, gpb, "interface"),
        Film(7, "top_driving", top, DRIVING, gpb, "interface"),
        Film(8, "top_outside", top, OUTSIDE, gpb, "interface"),
        Film(9, "upstream_lens", upb, LENS, gpb, "interface"),
        Film(10, "upstream_driving", upb, DRIVING, gpb, "interface"),
        Film(11, "downstream_outside", downb, OUTSIDE, gpb, "interface"),
        Film(12, "downstream_lens", downb, LENS, gpb, "interface"),
    ]
    m = Mesh()
    f = {fl.id: fl for fl in films}
    a_bulk = area_ratio * area
    a_wall = WALL_BORDER_COEFF * r * r
    borders = [Region(bulk, "bulk", "border", a_bulk),
               Region(top, "spanning_wall", "border", a_wall),
               Region(upb, "upstream_wall", "border", a_wall),
               Region(downb, "downstream_wall", "border", a_wall)]

    # --- bulk border around J: corners at distance r/sqrt(3) along the film directions
    jx, jy = 0.0, h
    rho = r / math.sqrt(3.0)
    c_span = m.add_vertex(jx, jy + rho, JUNCTION)
    # the lens arcs near J: points at distance rho from J along each arc
    dphi = 2.0 * math.asin(rho / (2.0 * radius))  # arc angle subtended by chord rho
    up_at_j = 2 * math.pi / 3 - 0.0  # angle of J on the upstream arc (centre (+foot, 0))
    down_at_j = math.pi / 3
    c_up_xy = np.array([foot + radius * math.cos(up_at_j + dphi),
                        radius * math.sin(up_at_j + dphi)])
    c_down_xy = np.array([-foot + radius * math.cos(down_at_j - dphi),
                          radius * math.sin(down_at_j - dphi)])
    c_up = m.add_vertex(*c_up_xy, JUNCTION)
    c_down = m.add_vertex(*c_down_xy, JUNCTION)

    def concave(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Arc of radius r from p to q bulging towards J (an ideal border side)."""
        chord = q - p
        half = 0.5 * float(np.linalg.norm(chord))
        mid = 0.5 * (p + q)
        away = mid - np.array([jx, jy])
        away /= np.linalg.norm(away)
        rr = max(r, half * 1.0001)
        centre = mid + away * math.sqrt(rr * rr - half * half)
        a0 = math.atan2(*(p - centre)[::-1])
        a1 = math.atan2(*(q - centre)[::-1])
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        n = segments(rr * abs(da), segment)
        return arc(centre, rr, a0, a0 + da, n)

    m.add_curve(concave(m.xy(c_down), m.xy(c_span)), c_down, c_span, bulk, OUTSIDE, film=f[4])
    m.add_curve(concave(m.xy(c_span), m.xy(c_up)), c_span, c_up, bulk, DRIVING, film=f[5])
    m.add_curve(concave(m.xy(c_up), m.xy(c_down)), c_up, c_down, bulk, LENS, film=f[6])

    # --- wall borders: apex at distance r from the wall above/below the contact
    def wall_border(x: float, y_wall: float, sign: int, region: int, left_film: Film,
                    right_film: Film) -> tuple[int, int, int]:
        """Apex, left and right wall corners of a border centred at x on the wall y_wall;
        sign = +1 for the bottom wall (border above it), -1 for the top wall."""
        apex = m.add_vertex(x, y_wall + sign * r, APEX)
        wall = BOTTOM if sign > 0 else TOP
        th = contact_angle
        wl = m.add_vertex(x - r, y_wall, WALL_CONTACT, constraint=wall,
                          wpsi=th if sign > 0 else -th)
        wr = m.add_vertex(x + r, y_wall, WALL_CONTACT, constraint=wall,
                          wpsi=math.pi - th if sign > 0 else th - math.pi)
        # quarter circles centred at (x -/+ r, y_wall + sign r)
        cl = (x - r, y_wall + sign * r)
        cr = (x + r, y_wall + sign * r)
        n = segments(r * math.pi / 2, segment)
        if sign > 0:  # bottom: right corner -> apex (left of the border) ... see docs
            m.add_curve(arc(cr, r, -math.pi / 2, -math.pi, n), wr, apex, region,
                        right_film.right, film=right_film)
            m.add_curve(arc(cl, r, 0.0, -math.pi / 2, n), apex, wl, region,
                        left_film.right, film=left_film)
        else:  # top: left corner -> apex -> right corner
            m.add_curve(arc(cl, r, math.pi / 2, 0.0, n), wl, apex, region,
                        left_film.right, film=left_film)
            m.add_curve(arc(cr, r, math.pi, math.pi / 2, n), apex, wr, region,
                        right_film.right, film=right_film)
        return apex, wl, wr

    t_apex, t_l, t_r = wall_border(0.0, width, -1, top, f[7], f[8])
    a_apex, a_l, a_r = wall_border(-foot, 0.0, 1, upb, f[10], f[9])
    b_apex, b_l, b_r = wall_border(foot, 0.0, 1, downb, f[12], f[11])

    # --- films between the borders
    span, up, down = f[1], f[2], f[3]
    m.add_curve(line(m.xy(c_span), m.xy(t_apex), segment), c_span, t_apex, DRIVING, OUTSIDE,
                film=span)
    a0 = math.pi - math.asin(r / radius)
    n_up = segments(radius * abs(up_at_j + dphi - a0), segment)
    pts = arc((foot, 0.0), radius, a0, up_at_j + dphi, n_up)
    pts[0] = m.xy(a_apex)
    m.add_curve(pts, a_apex, c_up, DRIVING, LENS, film=up)
    b0 = math.asin(r / radius)
    pts = arc((-foot, 0.0), radius, down_at_j - dphi, b0, n_up)
    pts[-1] = m.xy(b_apex)
    m.add_curve(pts, c_down, b_apex, OUTSIDE, LENS, film=down)

    # --- walls; the pieces under the wall borders have tension -gamma/2 so that the
    # minimiser itself keeps gamma_PB cos(theta) = gamma/2 at the wall corners
    def wall(p: int, q: int, left: int, tension: float = 0.0, constraint: int = BOTTOM):
        m.add_curve(np.array([m.xy(p), m.xy(q)]), p, q, left, NO_REGION, tension=tension,
                    constraint=constraint)

    wall(a_l, a_r, upb, -0.5)
    wall(a_r, b_l, LENS)
    wall(b_l, b_r, downb, -0.5)
    wall(t_r, t_l, top, -0.5, TOP)
    closing_walls(m, -upstream_length, width, a_l, t_l, DRIVING)

    # areas: the lens and borders as prescribed; the driving bubble as built
    areas = {LENS: area, bulk: a_bulk, top: a_wall, upb: a_wall, downb: a_wall, DRIVING: 0.0}
    m.close_regions(areas)
    set_area_as_built(m, DRIVING)
    return m, films, borders


def build(scene) -> tuple[Topology, Mesh]:
    """Topology and initial mesh of a lens scene (``[lens]``, dry or wet)."""
    seg = segment_target(scene)
    if scene.wet:
        pb = scene.plateau_borders
        m, films, borders = wet_lens_mesh(scene.lens.area, scene.channel.width, seg,
                                          pb.area_ratio, pb.contact_angle)
    else:
        m, films, borders = dry_lens_mesh(scene.lens.area, scene.channel.width, seg)
    body_area = {b["id"]: b["area"] for b in m.bodies}
    regions = [Region(OUTSIDE, "downstream", "gas"),
               Region(DRIVING, "driving", "driving", body_area[DRIVING]),
               Region(LENS, "lens", "bubble", body_area[LENS], number=1), *borders]
    lens_obs = [Observable("height", "height", steady=True),
                Observable("phi", "phi", steady=True)]
    drive_obs, rest = channel_observables(DRIVING, borders)
    observables = [*lens_obs, *drive_obs[:1],
                   Observable("lens_pressure", f"pres[{LENS}]"),
                   Observable("lens_area", f"body[{LENS}].volume"),
                   *drive_obs[1:], *rest]
    test = LensTest(leading_film=3, spanning_film=1,
                    bulk_border=borders[0].id if borders else 0,
                    leading_border=borders[3].id if borders else 0)
    topo = Topology("lens", regions=regions, films=films, corners=corners_of(m, films),
                    observables=observables, lens=test)
    topo.check()
    return topo, m
