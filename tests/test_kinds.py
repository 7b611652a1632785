"""Every block kind against every stage, target and the report: a kind a back end cannot handle fails loudly."""

import pytest

import pogc
from pogc.front import api
from pogc.ground import kinds
from pogc.ground.diagnostics import PogError
from pogc.ground.kinds import KINDS, TABLES, Kind
from pogc.report import analyse
from pogc.report.view import render_report
from pogc.targets import TARGETS, target_names


def test_every_kind_has_an_example_that_uses_it():
    for kind in KINDS.values():
        model = pogc.compile_source(kind.example, f"{kind.name}.pog")
        assert kind.name in {b.kind for b in model.blocks}, kind.name


def test_every_kind_table_has_a_rule_for_every_kind_it_covers():
    assert len(TABLES) >= 5  # derivation, block diagram, scheme (two), report
    for table in TABLES:
        for kind in KINDS.values():
            if table.applies_to(kind):
                assert kind.name in table, f"{table.owner} has no rule for `{kind.name}`"


@pytest.mark.parametrize("target", target_names())
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_through_every_target(kind, target):
    model = pogc.compile_source(KINDS[kind].example, f"{kind}.pog")
    if target == "spice":  # a model of chains has no netlist: refused (tests/test_importing.py writes networks)
        with pytest.raises(pogc.PogError, match="no network"):
            pogc.generate(model, (target,))
        return
    files = pogc.generate(model, (target,))
    if target == "network":  # a model of chains has no network to draw (tests/test_networks.py draws them)
        assert files == {}
        return
    assert files and all(data for data in files.values())


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_through_the_report(kind):
    model = pogc.compile_source(KINDS[kind].example, f"{kind}.pog")
    report = api.analyse(model)
    for style in ("text", "md", "html"):
        assert model.name in render_report(report, style, "pogc report")


@pytest.fixture
def dummy_kind():
    """A throw-away kind with a static block's facts, taught to every table but the one under test."""
    static = KINDS["static"]
    kind = kinds.register(Kind("dummy", "a kind no back end was taught", static.role, static.arguments,
                               static.positional, static.required, static.exactly_one_of, swaps=True,
                               example=static.example.replace("static(a)", "dummy(a)")))
    taught = []

    def teach_all_but(owner_fragment: str | None):
        skipped = [t for t in TABLES if owner_fragment and owner_fragment in t.owner]
        assert skipped or owner_fragment is None, owner_fragment
        for table in TABLES:
            if table not in skipped and table.applies_to(kind):
                table.teach("dummy", table["static"])
                taught.append(table)
        return pogc.compile_source(kind.example, "dummy.pog")
    yield teach_all_but
    for table in taught:
        table.forget("dummy")
    kinds.unregister("dummy")


@pytest.mark.parametrize("owner, run", [
    ("the block diagram", lambda model: pogc.generate(model, ("simulink",))),
    ("the scheme drawing", lambda model: pogc.generate(model, ("scheme",))),
    ("the report's dissipation table", lambda model: api.analyse(model)),
])
def test_a_back_end_not_taught_a_kind_fails_naming_it(dummy_kind, owner, run):
    model = dummy_kind(owner)
    with pytest.raises(PogError) as raised:
        run(model)
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P508"
    assert "`r` is of kind `dummy`" in diagnostic.message and owner in diagnostic.message
    assert diagnostic.span is not None and diagnostic.span.line == 4  # the block's declaration


def test_the_derivation_not_taught_a_kind_fails_naming_it(dummy_kind):
    with pytest.raises(PogError) as raised:
        dummy_kind("the derivation")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P508" and "`r` is of kind `dummy`" in diagnostic.message
    assert "derivation" in diagnostic.message and diagnostic.span.line == 4


def test_a_kind_taught_everywhere_works_everywhere(dummy_kind):
    model = dummy_kind(None)
    static = pogc.compile_source(KINDS["static"].example, "static.pog")
    assert model.A == static.A and model.B == static.B
    assert len(pogc.generate(model, ("all",))) == len(pogc.generate(static, ("all",)))
    assert [d.element for d in analyse(model).dissipations] == ["r", "g"]


def test_diagram_targets_cover_every_primitive():
    from pogc.targets import bdsim, simulink, xcos
    from pogc.targets.block_diagram import PRIMITIVES

    for table in (simulink.LIBRARY, simulink.TYPES, simulink.PARAMETERS, bdsim.CALLS, xcos.CELLS, xcos.EXPRS):
        for primitive in PRIMITIVES:
            assert primitive in table, (table.owner, primitive)
    assert set(TARGETS) >= {"simulink", "xcos", "bdsim"}


def test_a_diagram_primitive_without_a_rule_is_an_error_naming_target_and_primitive():
    from pogc.ground.kinds import UnsupportedKind
    from pogc.targets.xcos import CELLS

    with pytest.raises(UnsupportedKind, match="the xcos target has no rule for diagram block `lookup`"):
        CELLS["lookup"]
