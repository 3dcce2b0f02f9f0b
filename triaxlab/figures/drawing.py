"""Drawing each figure from its runs."""

from __future__ import annotations

from pathlib import Path

from .claims import fig4_map


def _q_strain(ax, r, label="simulated", color="k", reference=True, scale=1e3):
    eps = r["axial_strain"] * 100
    ax.plot(eps, r["deviatoric_stress"] / scale, color=color, lw=1.2, label=label)
    if reference:
        ax.plot(eps, r["quasi_static_stress"] / scale, color="g", lw=1.0, label="quasi-static reference")
    ax.set_xlabel("axial strain $\\varepsilon_a$ (%)")
    ax.set_ylabel("deviatoric stress q (kPa)")
    ax.grid(alpha=0.3)


def draw_fig3(runs, outdir: Path, pdf: bool):
    from ..plot import pyplot, save

    r = runs["fig3_yurakucho_multistage_creep"].result
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    _q_strain(a, r)
    a.set_title("(a) Yurakucho, $\\sigma_3$ = 10 kPa, steps held 300 s")
    a.legend()
    b.plot(r["time"], r["axial_strain"] * 100, "k-", lw=1.2)
    b.set_xlabel("time t (s)")
    b.set_ylabel("axial strain $\\varepsilon_a$ (%)")
    b.set_title("(b) strain against time")
    b.grid(alpha=0.3)
    return save(fig, outdir / "fig3", pdf, overwrite=True)


def draw_fig4(runs, outdir: Path, pdf: bool):
    from ..rate_map import plot_map

    return plot_map(fig4_map(runs), outdir / "fig4", "Yurakucho", pdf)


def draw_q_strain_single(name, title, outfile):
    def draw(runs, outdir: Path, pdf: bool):
        from ..plot import pyplot, save

        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        _q_strain(ax, runs[name].result)
        ax.set_title(title)
        ax.legend()
        return save(fig, outdir / outfile, pdf, overwrite=True)

    return draw


def draw_fig7(kind: str):
    def draw(runs, outdir: Path, pdf: bool):
        from ..plot import pyplot, save

        plt = pyplot()
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
        # The caption's colours: red and green weak Isotach (the higher pressure), blue and black strong.
        panels = ((axes[0], "miho", ((500, "tab:red"), (50, "tab:blue"))), (axes[1], "toyoura", ((400, "tab:green"), (40, "black"))))
        for number, (ax, sand, curves) in enumerate(panels):
            for p, color in curves:
                r = runs[f"fig7{kind}_{sand}_{p}kPa"].result
                if kind == "a":
                    ax.plot(r["axial_strain"] * 100, r["deviatoric_stress"] / (p * 1e3), color=color, label=f"$\\sigma_3$ = {p} kPa")
                    ax.plot(r["axial_strain"] * 100, r["quasi_static_stress"] / (p * 1e3), color=color, ls=":", lw=0.9)
                    ax.set_xlabel("axial strain $\\varepsilon_a$ (%)")
                    ax.set_ylabel("q / $\\sigma_3$ (dotted: quasi-static)")
                else:
                    sel = r["stage"] == 1
                    t = r["time"][sel] - r.stages[1].start_time
                    de = (r["axial_strain"][sel] - r["axial_strain"][sel][0]) * 100
                    ax.semilogx(t[1:], de[1:], color=color, label=f"$\\sigma_3$ = {p} kPa")
                    ax.set_xlabel("time since the stress step (s)")
                    ax.set_ylabel("creep strain $\\Delta\\varepsilon_a$ (%)")
            what = "100x strain-rate jump" if kind == "a" else "stress step held as creep"
            ax.set_title(f"({kind}-{'i' * (number + 1)}) {sand.capitalize()} sand: {what}")
            ax.grid(alpha=0.3)
            ax.legend()
        return save(fig, outdir / f"fig7{kind}", pdf, overwrite=True)

    return draw


def draw_fig6b_tesra(runs, outdir: Path, pdf: bool):
    """Beyond the paper: Fig. 6b's protocol under the unified law and under tesra, side by side."""
    from ..plot import pyplot, save

    unified, tesra = runs["fig6b_toyoura_rate_jumps"].result, runs["fig6b_toyoura_tesra"].result
    gamma_d = runs["fig6b_toyoura_tesra"].protocol.model_parameters().gamma_d
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    for ax, r, title in ((a, unified, "(a) unified law (isotach)"), (b, tesra, f"(b) tesra law, $\\gamma_d$ = {gamma_d * 100:g} % (TESRA)")):
        _q_strain(ax, r)
        ax.set_title(title)
        ax.legend()
    fig.suptitle("Beyond the paper: Toyoura, $\\sigma_3$ = 400 kPa, the rate jumps of Fig. 6b")
    return save(fig, outdir / "fig6b_tesra", pdf, overwrite=True)
