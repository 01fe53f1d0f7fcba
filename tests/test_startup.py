"""Start-up cost: what ``import pslc`` and the solver path load."""

import subprocess
import sys


def _run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def test_f2py_is_deferred_but_still_works():
    out = _run(
        "import sys, pslc, scipy.sparse\n"
        "from importlib.util import _LazyModule\n"
        "print(isinstance(sys.modules.get('numpy.f2py'), _LazyModule))\n"
        "import numpy.f2py\n"
        "print(callable(numpy.f2py.run_main), isinstance(sys.modules['numpy.f2py'], _LazyModule))\n")
    assert out.split() == ["True", "True", "False"]


def test_numpy_submodules_scipy_touches_are_deferred_and_work():
    out = _run(
        "import sys, pslc, scipy.sparse\n"
        "from importlib.util import _LazyModule\n"
        "print(all(isinstance(sys.modules.get(m), _LazyModule) for m in ('numpy.testing', 'numpy.ma')))\n"
        "import numpy as np\n"
        "print(np.ma.masked_array([1, 2], [0, 1]).sum(), np.random.default_rng(0).integers(0, 1))\n")
    assert out.split() == ["True", "1", "0"]


def test_import_pslc_stays_light():
    out = _run("import sys, pslc\nprint(sorted(m for m in ('numpy', 'scipy', 'lark', 'pydantic', 'clarabel', 'torch') "
               "if m in sys.modules))")
    assert out.strip() == "[]"
