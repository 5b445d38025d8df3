"""The manual builds with warnings as errors, and its generated references cover the code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def test_the_manual_builds_strictly(tmp_path: Path) -> None:
    out = tmp_path / "html"
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(ROOT / "docs"), str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    config = (out / "reference" / "configuration.html").read_text(encoding="utf-8")
    from adapters.registry import specs

    for spec in specs():  # every adapter's table and flags are in the generated reference
        assert f"[{spec.section.name}]" in config, spec.name
        for option in spec.section.options:
            if option.flag:
                assert option.flag in config, option.flag
    import dataclasses

    from streamer.animation import AnimationConfig

    animation = config.split('id="config-animation"', 1)[1].split('<section', 1)[0]
    for f in dataclasses.fields(AnimationConfig):  # every [animation] key, in its own section
        assert f"<code class=\"docutils literal notranslate\"><span class=\"pre\">{f.name}" \
            f"</span></code>" in animation, f.name
    assert "--seed" in animation
    method = (out / "method.html").read_text(encoding="utf-8")
    for figure in ("fig07_k_sweep", "fig09_alpha_sweep", "fig11_removal", "fig13_contexts"):
        assert f"{figure}.png" in method and f"{figure}_default.png" in method, figure
        assert (out / "_images" / f"{figure}.png").is_file(), figure
    cli = (out / "reference" / "cli.html").read_text(encoding="utf-8")
    assert "kansei serve" in cli and "--max-text-chars" in cli
