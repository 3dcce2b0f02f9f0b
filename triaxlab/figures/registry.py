"""The figures triaxlab reproduces: each one's protocols, its claims and how it is drawn."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .claims import Claim, claims_fig3, claims_fig4, claims_fig6a, claims_fig6b, claims_fig6b_tesra, claims_fig7a, claims_fig7b
from .drawing import draw_fig3, draw_fig4, draw_fig6b_tesra, draw_fig7, draw_q_strain_single
from .runs import Run

FIGURE_KEYS = ("fig3", "fig4", "fig6a", "fig6b", "fig6b_tesra", "fig7a", "fig7b")
#: the figures that go beyond the paper (an open question it leaves), marked so wherever they are shown
EXTENSIONS = ("fig6b_tesra",)


@dataclass
class Figure:
    key: str
    title: str
    protocols: tuple[str, ...]
    claims: Callable[[dict[str, Run]], list[Claim]]
    draw: Callable[[dict[str, Run], Path, bool], list[Path]]
    extra: dict = field(default_factory=dict)



FIGURES: dict[str, Figure] = {
    "fig3": Figure("fig3", "Multi-stage creep, Yurakucho sand", ("fig3_yurakucho_multistage_creep",), claims_fig3, draw_fig3),
    "fig4": Figure("fig4", "Viscous share against strain rate and p', Yurakucho sand", (), claims_fig4, draw_fig4),
    "fig6a": Figure(
        "fig6a", "Rate jumps, Miho sand at 50 kPa", ("fig6a_miho_rate_jumps",), claims_fig6a,
        draw_q_strain_single("fig6a_miho_rate_jumps", "(a) Miho, $\\sigma_3$ = 50 kPa, 0.1–10 $\\dot\\varepsilon_0$", "fig6a"),
    ),
    "fig6b": Figure(
        "fig6b", "Rate jumps, Toyoura sand at 400 kPa", ("fig6b_toyoura_rate_jumps",), claims_fig6b,
        draw_q_strain_single("fig6b_toyoura_rate_jumps", "(b) Toyoura, $\\sigma_3$ = 400 kPa, 0.1–20 $\\dot\\varepsilon_0$", "fig6b"),
    ),
    "fig6b_tesra": Figure(
        "fig6b_tesra", "Beyond the paper: Fig. 6b's jumps under the unified and the tesra law, Toyoura at 400 kPa",
        ("fig6b_toyoura_rate_jumps", "fig6b_toyoura_tesra"), claims_fig6b_tesra, draw_fig6b_tesra,
    ),
    "fig7a": Figure(
        "fig7a", "100x rate jump at two pressures",
        ("fig7a_miho_50kPa", "fig7a_miho_500kPa", "fig7a_toyoura_400kPa", "fig7a_toyoura_40kPa"), claims_fig7a, draw_fig7("a"),
    ),
    "fig7b": Figure(
        "fig7b", "Stress step held as creep at two pressures",
        ("fig7b_miho_50kPa", "fig7b_miho_500kPa", "fig7b_toyoura_400kPa", "fig7b_toyoura_40kPa"), claims_fig7b, draw_fig7("b"),
    ),
}
