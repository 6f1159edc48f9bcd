"""The set-up step and `cmake --install` make `import pneuma` work from any directory."""
import os
import re
import subprocess

import pytest

PYTHON = "/usr/bin/python3"
PROBE = "import pneuma, sys; r = pneuma.solve(pneuma.Problem.shipped('chamber-sine')); print(pneuma.__file__); print(r.status)"


def clean_env():
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_LIBRARY_PATH")}


def test_install_python_sh_puts_the_build_on_the_path(repo, build_dir, tmp_path):
    site = tmp_path / "site"
    subprocess.run(["bash", os.path.join(repo, "scripts", "install_python.sh"), os.path.join(build_dir, "python"),
                    str(site)], check=True, capture_output=True)
    assert (site / "pneuma.pth").read_text().strip() == os.path.realpath(os.path.join(build_dir, "python"))
    # The site directory's .pth is read as python3 reads its own at start-up.
    proc = subprocess.run([PYTHON, "-c", f"import site; site.addsitedir({str(site)!r}); {PROBE}"], cwd="/",
                          env=clean_env(), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    file, status = proc.stdout.split()
    assert file.startswith(os.path.realpath(build_dir)) and status == "converged"


def test_install_script_refuses_a_missing_package(repo, tmp_path):
    proc = subprocess.run(["bash", os.path.join(repo, "scripts", "install_python.sh"), str(tmp_path), str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "not a built package" in proc.stderr


def test_cmake_install_is_relocatable(build_dir, tmp_path):
    with open(os.path.join(build_dir, "CMakeCache.txt")) as f:
        install_dir = re.search(r"^PNEUMA_PYTHON_INSTALL_DIR:\w+=(.*)$", f.read(), flags=re.M).group(1)
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", build_dir, "--prefix", str(prefix)], check=True, capture_output=True)
    package = prefix / install_dir / "pneuma"
    assert (package / "__init__.py").is_file() and (package / "__init__.pyi").is_file() and (package / "py.typed").is_file()
    # The installed extension loads the installed libraries (its RPATH), not the build tree's.
    probe = PROBE + ("; libs = {l.split()[-1] for l in open('/proc/self/maps') if 'libpneuma' in l}"
                     "; print(bool(libs) and all(p.startswith(sys.argv[1]) for p in libs))")
    env = dict(clean_env(), PYTHONPATH=str(prefix / install_dir))
    proc = subprocess.run([PYTHON, "-c", probe, str(prefix)], cwd="/", env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    file, status, from_prefix = proc.stdout.split()
    assert file.startswith(str(prefix)) and status == "converged" and from_prefix == "True"
