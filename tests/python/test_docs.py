"""Every public name has a docstring and a stub."""
import inspect
import os

import pneuma


def public_names():
    return [n for n in pneuma.__all__]


def test_every_public_function_and_class_is_documented():
    for name in public_names():
        obj = getattr(pneuma, name)
        assert obj.__doc__ and len(obj.__doc__.strip()) > 30, name
        if inspect.isclass(obj) and obj is not pneuma.ProblemError:
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                doc = getattr(member, "__doc__", None)
                assert doc and doc.strip(), f"{name}.{attr}"


def test_help_of_solve_names_its_arguments():
    doc = pneuma.solve.__doc__
    for word in ("settings", "warm_start", "GIL", "solver"):
        assert word in doc


def test_stubs_cover_every_public_name():
    stub = os.path.join(os.path.dirname(pneuma.__file__), "__init__.pyi")
    with open(stub, encoding="utf-8") as f:
        text = f.read()
    for name in public_names():
        assert f"def {name}(" in text or f"class {name}" in text, name
    for attr in vars(pneuma.Problem):
        if not attr.startswith("_"):
            assert f"def {attr}(" in text, f"Problem.{attr}"
    for attr in vars(pneuma.Result):
        if not attr.startswith("_"):
            assert f"def {attr}(" in text, f"Result.{attr}"
    assert os.path.isfile(os.path.join(os.path.dirname(pneuma.__file__), "py.typed"))
