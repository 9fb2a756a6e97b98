"""Passes and their programs: every program variant of every pass compiles, every uniform a pass sets is
declared in its GLSL source, every uniform the compiled program uses is one its pass sets, setting an
undeclared name is an error while a declared one the compiler dropped is accepted, and every render mode
has exactly one pass."""
import pytest

from splatview.app.render_geometry import Mode


def _variants(renderer):
    for p in renderer.passes:
        for key, spec in p.programs.items():
            for defines in spec.variants:
                yield p, key, spec, defines


def test_every_program_declares_the_uniforms_its_pass_sets(renderer):
    seen = 0
    for p, key, spec, defines in _variants(renderer):
        prog = renderer.program(spec, defines)          # compiles (a GLSL error raises here)
        assert spec.uniforms <= prog.declared, (p.name, key, defines, sorted(spec.uniforms - prog.declared))
        assert prog.active <= spec.uniforms, (p.name, key, defines, sorted(prog.active - spec.uniforms))
        seen += 1
    assert seen >= 19          # 8 passes; mesh alone has 3 shadings x lit/unlit


def test_undeclared_uniform_is_an_error_and_an_optimised_away_one_is_not(renderer):
    from splatview.app.gpu.passes import MeshPass
    from splatview.app.gpu.programs import ProgramSpec, UniformError
    from splatview.shaders import Shading
    spec = MeshPass.programs["main"]
    unlit = renderer.program(spec, {"SHADING": int(Shading.PHONG), "UNLIT": 1})
    assert "u_lighting" in unlit.declared and "u_lighting" not in unlit.active     # dropped by the compiler
    unlit.set("u_lighting", True)                                                  # accepted, no effect
    with pytest.raises(UniformError, match="u_lightning"):
        unlit.set("u_lightning", True)                # a typo: not listed by the pass
    typo = ProgramSpec(spec.vert, spec.frag, spec.uniforms | {"u_lightning"})
    prog = renderer.program(typo, {"SHADING": int(Shading.PHONG)})
    with pytest.raises(UniformError, match="declared"):
        prog.set("u_lightning", True)                 # listed, but the source declares no such uniform


def test_every_mode_has_one_pass(renderer):
    owners = {m: [p.name for p in renderer.passes if m in p.modes] for m in Mode}
    assert all(len(v) == 1 for v in owners.values()), owners


def test_uniform_declarations_are_unconditional():
    """declared_uniforms reads the source without a preprocessor: it holds only while no uniform is
    declared inside #if/#ifdef blocks (a variant would then lack a name the parser lists)."""
    from importlib import resources

    from splatview import shaders
    root = resources.files(shaders.__name__)
    files = [f for f in root.iterdir() if f.name.endswith((".vert", ".frag"))]
    files += [f for f in (root / "include").iterdir() if f.name.endswith(".glsl")]
    assert len(files) >= 15
    for f in files:
        depth = 0
        for line in f.read_text(encoding="utf-8").splitlines():
            s = line.strip()
            if s.startswith("#if"):
                depth += 1
            elif s.startswith("#endif"):
                depth -= 1
            elif s.startswith("uniform "):
                assert depth == 0, f"{f.name}: {s}"
