"""An HTML template for `dvc plots show` that renders with no network.

DVC's default page loads vega, vega-lite and vega-embed from a CDN and stays
blank offline. This template carries the three libraries inline, taken from
their npm packages (installed once into a local folder with the machine's
npm), and keeps DVC's ``{plot_divs}`` placeholder::

    hdvmass plots-template                       # -> build/dvc_plots_offline.html
    dvc plots show --html-template build/dvc_plots_offline.html

Versions: vega-lite 5.2.0 and vega-embed 6.18.2 are the ones dvc-render's
page asks for; vega-lite 5.2.0 needs vega >= 5.21 (dvc-render names 5.20.2,
which npm refuses beside it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

from hdvmass.errors import ConfigError

# package -> (version, file inside the package)
VEGA_PACKAGES: dict[str, tuple[str, str]] = {
    "vega": ("5.21.0", "build/vega.min.js"),
    "vega-lite": ("5.2.0", "build/vega-lite.min.js"),
    "vega-embed": ("6.18.2", "build/vega-embed.min.js"),
}

PAGE = """<!DOCTYPE html>
<html>
<head>
    <meta charset="utf-8">
    {{refresh_tag}}
    <title>hdvmass plots</title>
{scripts}
    <style>
        body {{ font-family: sans-serif; }}
        table {{ border-spacing: 15px; }}
    </style>
</head>
<body>
    {{plot_divs}}
</body>
</html>
"""


def _installed_version(npm_dir: Path, package: str) -> str | None:
    manifest = npm_dir / "node_modules" / package / "package.json"
    if not manifest.is_file():
        return None
    return str(json.loads(manifest.read_text()).get("version"))


def install_packages(npm_dir: str | os.PathLike[str]) -> Path:
    """Make sure ``npm_dir/node_modules`` holds the pinned packages; install them with npm when not."""
    npm_dir = Path(npm_dir)
    wanted = [f"{p}@{v}" for p, (v, _) in VEGA_PACKAGES.items() if _installed_version(npm_dir, p) != v]
    if not wanted:
        return npm_dir
    npm = shutil.which("npm")
    if npm is None:
        raise ConfigError("plots-template: npm was not found on PATH; it is needed once to fetch "
                          f"{', '.join(wanted)} (install Node.js/npm, or pass --npm-dir with those packages)")
    npm_dir.mkdir(parents=True, exist_ok=True)
    res = subprocess.run([npm, "install", "--no-save", "--no-audit", "--no-fund", "--prefix", str(npm_dir), *wanted],
                         capture_output=True, text=True)
    if res.returncode != 0:
        tail = (res.stderr or res.stdout).strip().splitlines()[-5:]
        raise ConfigError(f"plots-template: `npm install {' '.join(wanted)}` failed (exit {res.returncode}): "
                          + " | ".join(tail))
    return npm_dir


def offline_template(npm_dir: str | os.PathLike[str]) -> str:
    """The page with the three libraries inline (a ``</script`` inside them would end the tag: escaped)."""
    npm_dir = Path(npm_dir)
    blocks = []
    for package, (version, rel) in VEGA_PACKAGES.items():
        path = npm_dir / "node_modules" / package / rel
        if _installed_version(npm_dir, package) != version or not path.is_file():
            raise ConfigError(f"plots-template: {path} missing or not version {version} (run install_packages)")
        code = path.read_text(encoding="utf8").replace("</script", "<\\/script")
        blocks.append(f"    <!-- {package} {version} (npm) -->\n    <script>{code}</script>")
    page = PAGE.format(scripts="\n".join(blocks))
    return page


def write_template(out: str | os.PathLike[str], npm_dir: str | os.PathLike[str]) -> Path:
    from hdvmass.io.atomic import write_text_output

    out, npm_dir = Path(out), Path(npm_dir)
    if out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; expected a file path (.html)")
    if npm_dir.exists() and not npm_dir.is_dir():
        raise ConfigError(f"--npm-dir {npm_dir}: is a file; expected a folder for npm to install vega into")
    out.parent.mkdir(parents=True, exist_ok=True)
    text = offline_template(install_packages(npm_dir))
    return write_text_output(out, text)
