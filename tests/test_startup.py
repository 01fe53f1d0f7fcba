"""Start-up cost: what ``import pslc`` and the solver path load."""

import subprocess
import sys


def _run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


CLI = "import pslc.cli, pslc._lazy; pslc._lazy.defer_unused_imports()\n"  # what `pslc ...` does first


def test_import_pslc_leaves_the_import_system_alone():
    out = _run("import sys\nbefore = list(sys.meta_path)\nimport pslc, pslc.api, pslc.pipeline\n"
               "print(sys.meta_path == before)\n")
    assert out.split() == ["True"]


def test_the_cli_defers_the_unused_numpy_submodules():
    out = _run("import sys\nfrom pslc.cli import main\n"
               "try:\n    main(['--version'])\nexcept SystemExit:\n    pass\n"
               "from pslc._lazy import _DeferredModules\n"
               "print(any(isinstance(f, _DeferredModules) for f in sys.meta_path))\n")
    assert out.split()[-1] == "True"


def test_f2py_is_deferred_but_still_works():
    out = _run(
        CLI + "import sys, scipy.sparse\n"
        "from importlib.util import _LazyModule\n"
        "print(isinstance(sys.modules.get('numpy.f2py'), _LazyModule))\n"
        "import numpy.f2py\n"
        "print(callable(numpy.f2py.run_main), isinstance(sys.modules['numpy.f2py'], _LazyModule))\n")
    assert out.split() == ["True", "True", "False"]


def test_numpy_submodules_scipy_touches_are_deferred_and_work():
    out = _run(
        CLI + "import sys, scipy.sparse\n"
        "from importlib.util import _LazyModule\n"
        "print(all(isinstance(sys.modules.get(m), _LazyModule) for m in ('numpy.testing', 'numpy.ma')))\n"
        "import numpy as np\n"
        "print(np.ma.masked_array([1, 2], [0, 1]).sum(), np.random.default_rng(0).integers(0, 1))\n")
    assert out.split() == ["True", "1", "0"]


def test_import_pslc_stays_light():
    out = _run("import sys, pslc\nprint(sorted(m for m in ('numpy', 'scipy', 'lark', 'pydantic', 'clarabel', 'torch') "
               "if m in sys.modules))")
    assert out.strip() == "[]"
