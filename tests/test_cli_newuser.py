"""A new user's path (issue 24): the inputs named where a newcomer looks first, real
drawings that load, tables and JSON that carry their units, the envs' range checks."""

from __future__ import annotations

import pytest

from probe_cli import main

#: Every input PART can be, as a newcomer would look for it.
INPUT_WORDS = (".dxf", ".svg", ".json", ".geojson", ".wkt", ".stl", ".obj", ".ply", "mesh:")


@pytest.mark.parametrize("argv", [["--help"], ["plan", "--help"]])
def test_help_names_every_input(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for word in (*INPUT_WORDS, ".step/.stp (with the [step] extra)"):
        assert word in text, word


def test_parts_names_every_input_and_the_mesh_builtins(capsys):
    assert main(["parts"]) == 0
    text = capsys.readouterr().out
    for word in (*INPUT_WORDS, "mesh:block-pocket", "mesh:tetrahedron", ".step"):
        assert word in text, word


# -- §5: the envs take the planner's range checks -------------------------------------------
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"eps": 1e10}, "eps=1e+10 mm is not below the part radius"),
        ({"eps": 1e154}, "eps=1e+154 mm is not below the part radius"),
        ({"sigma": 0.3, "eps": 0.3}, "eps=0.3 mm is not below sigma=0.3 mm"),
        ({"sigma": 1e300}, "sigma=1e+300 allows rotations"),
    ],
)
def test_envs_refuse_what_probe_plan_refuses_in_its_words(kwargs, message):
    import warnings

    from envs.active import ActiveProbingEnv
    from envs.placement import ProbePlacementEnv

    for cls in (ProbePlacementEnv, ActiveProbingEnv):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no numpy overflow on the way
            with pytest.raises(ValueError, match="^" + message.replace("+", r"\+")):
                cls(parts=["triangle", "random"], **kwargs)
    # The same line as the command line's, from the same function.
    from planner import Part, plan

    with pytest.raises(ValueError, match="^" + message.replace("+", r"\+")):
        plan(Part.builtin("triangle"), kwargs.get("sigma", 0.3), kwargs.get("eps", 0.025))


def test_a_plan_in_other_units_names_the_units(tmp_path, capsys):
    stored = tmp_path / "inch.json"
    argv = ["plan", "l-bracket", "--units", "in", "--sigma", "0.02", "--eps", "0.001"]
    assert main([*argv, "--method", "greedy", "--json", str(stored)]) == 0
    capsys.readouterr()
    assert main(["plan", "l-bracket", "--plan", str(stored)]) == 2
    err = capsys.readouterr().err
    assert "'l-bracket' (6 edges) in in, not for 'l-bracket' (6 edges) in mm" in err
    assert "the units differ (in, not mm)" in err


def test_a_mesh_plan_in_other_units_names_the_units():
    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

    mesh = Mesh.builtin("tetrahedron")
    s = plan_mesh(mesh.converted("in"), sigma=0.01, eps=0.001, method="greedy")
    with pytest.raises(ValueError, match=r"in in, not for 'tetrahedron' \(4 faces\) in mm"):
        s.check_matches(mesh)


# -- §3: real drawings ------------------------------------------------------------------
def _rect(space, x0, w=30.0, h=20.0):
    space.add_lwpolyline([(x0, 0), (x0 + w, 0), (x0 + w, h), (x0, h)], close=True)


@pytest.fixture
def drawings(tmp_path):
    """The drawings a new user brought, built with ezdxf: paper space only, two sheets,
    two tied views, an empty one (no units either), and a PNG named as each format."""
    import ezdxf

    out = {}
    doc = ezdxf.new(units=4)
    _rect(doc.paperspace("Layout1"), 0.0)  # model space empty, as SolidWorks prints
    out["paper"] = tmp_path / "paper.dxf"
    doc.saveas(out["paper"])
    doc = ezdxf.new(units=4)
    _rect(doc.paperspace("Layout1"), 0.0)
    doc.layouts.new("Sheet2").add_lwpolyline([(0, 0), (40, 0), (0, 30)], close=True)
    out["sheets"] = tmp_path / "sheets.dxf"
    doc.saveas(out["sheets"])
    doc = ezdxf.new(units=4)
    _rect(doc.modelspace(), 50.0)  # listed first: the numbers go by area, then position
    _rect(doc.modelspace(), 0.0)
    doc.modelspace().add_circle((65, 10), 3)
    out["tied"] = tmp_path / "tied.dxf"
    doc.saveas(out["tied"])
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 0
    del doc.header["$MEASUREMENT"]
    out["empty"] = tmp_path / "empty.dxf"
    doc.saveas(out["empty"])
    png = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 2
    for suffix in ("dxf", "svg", "json", "wkt", "stl", "obj"):
        out[f"png.{suffix}"] = tmp_path / f"image.{suffix}"
        out[f"png.{suffix}"].write_bytes(png)
    return out


def test_paper_space_only_is_read_from_its_layout(drawings, capsys):
    from planner import Part

    part = Part.from_file(drawings["paper"])
    assert part.n_edges == 4 and part.area == pytest.approx(600.0)
    assert "model space is empty: read from paper-space layout 'Layout1'" in part.notes
    assert main(["plan", str(drawings["paper"]), "--method", "greedy"]) == 0
    assert "read from paper-space layout 'Layout1'" in capsys.readouterr().out


def test_several_layouts_take_the_first_with_geometry_or_the_one_named(drawings, capsys):
    from planner import Part

    first = Part.from_file(drawings["sheets"])
    assert first.n_edges == 4
    assert any("layout 'Sheet2' holds geometry too" in n for n in first.notes)
    assert Part.from_file(drawings["sheets"], layout="sheet2").n_edges == 3
    assert main(["plan", str(drawings["sheets"]), "--layout", "Sheet2", "--method", "greedy"]) == 0
    assert "3 edges" in capsys.readouterr().out
    assert main(["plan", str(drawings["sheets"]), "--layout", "Sheet9"]) == 2
    err = capsys.readouterr().err.strip()
    assert "no layout 'Sheet9'" in err and "'Sheet2'" in err and "\n" not in err


def test_tied_outlines_are_named_and_loop_picks_another(drawings, tmp_path, capsys):
    from planner import Part, plan

    one = Part.from_file(drawings["tied"])
    tied = [n for n in one.notes if "tied for the largest" in n]
    assert tied and "loop 1 at (0, 0)" in tied[0] and "loop 2 at (50, 0)" in tied[0]
    assert one.vertices[:, 0].min() == pytest.approx(0.0)
    two = Part.from_file(drawings["tied"], loop=2)
    assert two.vertices[:, 0].min() == pytest.approx(50.0)
    assert any("hole" in n for n in two.notes)  # its bore is the second view's
    assert len(two.holes) == 1 and two.converted("in").holes[0].max() < 4  # kept, scaled
    # The plot says which outline was taken, and draws the bore (dashed, white).
    fig = plan(two, method="greedy").plot()
    assert "outline: loop 2 taken" in fig.axes[0].get_title()
    dashed = [p for p in fig.axes[0].patches if p.get_linestyle() == "--"]
    assert len(dashed) == 1
    png = tmp_path / "tied.png"
    assert main(["plan", str(drawings["tied"]), "--loop", "2", "--plot", str(png)]) == 0
    assert "--loop N picks another" in capsys.readouterr().out and png.exists()
    assert main(["plan", str(drawings["tied"]), "--loop", "3"]) == 2
    assert "the drawing has 2 outlines" in capsys.readouterr().err


def test_an_empty_drawing_is_no_geometry_not_a_units_error(drawings, capsys):
    assert main(["plan", str(drawings["empty"])]) == 2
    err = capsys.readouterr().err
    assert "no geometry" in err and "units" not in err


@pytest.mark.parametrize(
    "suffix, name", [("dxf", "a DXF"), ("svg", "an SVG"), ("json", "a JSON"), ("wkt", "a WKT"),
                     ("stl", "an STL"), ("obj", "an OBJ")],
)  # fmt: skip
def test_a_png_named_as_a_part_file_is_refused_in_one_line(drawings, suffix, name, capsys):
    assert main(["plan", str(drawings[f"png.{suffix}"])]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"image.{suffix}: not {name} file (a PNG image)"), err


# -- §4: what comes out ---------------------------------------------------------------------
def test_compare_conveyor_json_is_strict_with_an_infinite_gamma(tmp_path, monkeypatch, capsys):
    import json
    import math

    import probe_cli.conveyor as conveyor

    real = conveyor.compare_conveyor

    def with_an_unbounded_row(plan, seed=None):
        rows = real(plan, seed=seed)
        rows[-1] = {**rows[-1], "gamma": math.inf, "reaches": False}  # too few beams
        return rows

    monkeypatch.setattr(conveyor, "compare_conveyor", with_an_unbounded_row)
    out = tmp_path / "rows.json"
    argv = ["compare", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--eps", "0.02"]
    assert main([*argv, "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| Gamma (mm) |" in table and "| inf |" in table

    def refuse(name):
        raise AssertionError(f"not strict JSON: {name}")

    rows = json.loads(out.read_text(), parse_constant=refuse)
    assert rows[-1]["gamma"] is None and rows[-1]["reaches"] is False
    assert all(r["gamma"] > 0 for r in rows[:-1])


def test_compare_tables_carry_units(capsys):
    assert main(["compare", "triangle", "--k", "3", "--sigma", "0.3"]) == 0
    text = capsys.readouterr().out
    assert "Gamma_all = " in text and "Gamma (mm), k=3" in text
    assert [line for line in text.splitlines() if "Gamma_all" in line][0].endswith(" mm")


def test_validate_summary_carries_units():
    from probe_cli.campaign import summary_table

    text = summary_table({"gamma": 0.0672, "gamma_certified": 0.0687, "max_ratio": 0.35}, "in")
    lines = dict(line.split() for line in text.splitlines() if "ratio" in line)
    assert "gamma  0.0672 in" in text and "gamma_certified  0.0687 in" in text
    assert lines == {"max_ratio": "0.35"}  # ratios are pure numbers


def test_plan_names_auto_with_the_method_it_returned(capsys):
    assert main(["plan", "t-slot"]) == 0
    method = [line.split(None, 1)[1] for line in capsys.readouterr().out.splitlines()
              if line.strip().startswith("method")]  # fmt: skip
    assert method and method[0].startswith("auto (") and method[0].endswith(")")
    assert main(["plan", "t-slot", "--method", "greedy"]) == 0
    assert "method  greedy" in capsys.readouterr().out


def test_a_conveyor_plan_with_eps_says_eps_given_not_no_timing(capsys):
    assert main(["plan", "l-bracket", "--conveyor", "20", "--eps", "0.02"]) == 0
    text = capsys.readouterr().out
    assert "eps given" in text and "no timing" not in text
    assert "scan_rate" not in text  # the timing formula is not eps's source here
    assert main(["plan", "l-bracket", "--conveyor", "20"]) == 0
    text = capsys.readouterr().out
    assert "the default eps" in text and "eps given" not in text  # nothing was given


# -- §2: progress -----------------------------------------------------------------------------
class _Recorder:
    def __init__(self):
        self.events = []

    def start(self, task, total):
        self.events.append(("start", task, total))

    def step(self, label):
        self.events.append(label)

    def expect(self, total):
        self.events.append(("expect", total))

    def finish(self):
        self.events.append("finish")


@pytest.mark.parametrize("part", ["triangle", "mesh:tetrahedron"])
def test_plans_report_their_stages_to_a_plain_listener(part):
    from planner.planar.part import Part
    from planner.planar.strategy import plan
    from planner.progress import PLAN_STAGES, reporting
    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

    r = _Recorder()
    with reporting(r, "plan", len(PLAN_STAGES)):
        if part.startswith("mesh:"):
            plan_mesh(Mesh.builtin(part[5:]), sigma=0.3, eps=0.025, method="greedy")
        else:
            plan(Part.builtin(part), 0.3, method="greedy")
    assert r.events == [("start", "plan", 3), *PLAN_STAGES, "finish"]


def test_compare_reports_every_method_and_its_count():
    from planner.peers.compare import PEERS, compare
    from planner.planar.part import Part
    from planner.planar.probes import candidates
    from planner.progress import reporting

    r = _Recorder()
    with reporting(r, "compare", None):
        compare(candidates(Part.builtin("triangle"), 0.3), 0.025, [3, 4])
    steps = [e for e in r.events if isinstance(e, str) and e != "finish"]
    expected = ("expect", 2 * (len(PEERS) + 3) + len(PEERS) + 3)
    assert expected in r.events and len(steps) <= expected[1]
    assert "exact, k=4" in steps and "bg: count at the target" in steps


class _Terminal:
    """A stderr that says it is a terminal (tqdm then draws), as a user's would."""

    def __init__(self):
        import io

        self.buffer = io.StringIO()

    def isatty(self):
        return True

    def write(self, text):
        return self.buffer.write(text)

    def flush(self):
        pass


@pytest.mark.parametrize("quiet", [False, True])
def test_the_cli_draws_a_bar_on_a_terminal_unless_quiet(quiet, monkeypatch, capsys):
    import sys
    import time

    import probe_cli.progress as progress
    from planner.peers import compare as peers

    monkeypatch.setattr(progress, "DELAY_S", 0.05)
    real = peers.fixed_k

    def slow(*args, **kwargs):  # long enough work for the bar to appear
        time.sleep(0.1)
        return real(*args, **kwargs)

    monkeypatch.setattr(peers, "fixed_k", slow)
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    argv = ["compare", "triangle", "--k", "3", "--sigma", "0.3"] + (["--quiet"] if quiet else [])
    assert main(argv) == 0
    drawn = terminal.buffer.getvalue()
    assert ("probe compare" in drawn) is not quiet
    assert "| method |" in capsys.readouterr().out  # the report itself is untouched


def test_plots_name_their_units_and_method():
    from planner.conveyor.plan import plan_conveyor
    from planner.conveyor.plot import plot_conveyor
    from planner.planar.part import Part
    from planner.planar.strategy import plan

    part = Part.builtin("t-slot").converted("in")
    ax = plan(part, 0.02, 0.001).plot().axes[0]
    title = ax.get_title()
    assert "sigma = 0.02 in, eps = 0.001 in" in title and "(auto (" in title
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (in)", "y (in)")
    numbers = [t for t in ax.texts if t.get_text().isdigit()]
    assert numbers and min(t.get_fontsize() for t in numbers) >= 10
    belt = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    ax = plot_conveyor(belt).axes[0]
    assert ax.get_xlabel() == "x (mm)" and "sigma 0.3 mm, eps 0.1 mm" in ax.get_title()


def test_bench_tables_say_the_settings_they_were_measured_at():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "bench_table.py"
    spec = importlib.util.spec_from_file_location("bench_table", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = {"part": "random:400:2:star", "sigma": 0.05, "eps": 0.0025, "candidates": 797,
           "count": 5, "lower_bound": 4, "t_plan": 1.42}  # fmt: skip
    lines: list[str] = []
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "planner.json").write_text(json.dumps({"plans": [row]}))
        bench._planner(Path(tmp), lines)
    text = "\n".join(lines)
    assert "default plan" not in text  # measured at sigma 0.05, not at the defaults
    assert "| plan | sigma | eps |" in text and "| random:400:2:star | 0.05 | 0.0025 |" in text


def test_probe_starts_print_at_a_precision_relative_to_the_part():
    import re

    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh
    from probe_cli.spatial import table

    metres = Mesh.builtin("tetrahedron").converted("m")  # R = 0.0166 m
    s = plan_mesh(metres, sigma=0.0005, eps=0.000025, method="greedy")
    row = table(s).splitlines()[10]
    start = re.search(r"\(([^)]*)\)", row).group(1).split(", ")
    assert all(len(c.split(".")[1]) >= 6 for c in start), row  # 1 mm was 0.001 here


def test_a_plan_of_another_view_says_where_and_loop_matches_it(drawings, tmp_path, capsys):
    stored = tmp_path / "view2.json"
    tied = str(drawings["tied"])
    assert main(["plan", tied, "--loop", "2", "--method", "greedy", "--json", str(stored)]) == 0
    capsys.readouterr()
    assert main(["plan", tied, "--plan", str(stored)]) == 2
    assert "another outline (lowest-left point (50.0, 0.0) in the plan" in capsys.readouterr().err
    assert main(["plan", tied, "--plan", str(stored), "--loop", "2"]) == 0
