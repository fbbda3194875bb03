"""The paper's method for any plant of its class (3): description file -> derivation -> plain Python modules.

``load`` reads a plant description (TOML, data only), ``derive`` carries out the paper's
steps with sympy (form (3), the class checks, psi, the regular form (4)-(5), the NSTSMC
chain (6)-(17) in its non-singular and exact forms, LQR and linear-SMC baselines),
``write_modules`` writes the plant and the laws as plain Python, ``report`` the derivation
as Markdown with LaTeX. sympy is needed here only; the generated modules never import it.
"""

from .codegen import import_generated, law_module, module_names, plant_module, write_modules
from .derivation import Derivation, derive
from .description import PlantDescription, load, loads
from .errors import ClassError, DerivationCheckError, DescriptionError, DesignError, DimensionError, ExpressionError
from .report import report


def build(path: str, out_dir: str) -> tuple:
    """Load ``path``, derive, and write the plant module, the laws module and ``<name>_derivation.md``.

    Raises:
        DesignError: the description is refused; nothing is written.
    """
    der = derive(load(path))
    stem = module_names(der.plant.name)[0].removesuffix("_plant")
    return write_modules(der, out_dir, {f"{stem}_derivation.md": report(der)})


__all__ = [
    "ClassError", "DerivationCheckError", "DescriptionError", "DesignError", "DimensionError", "ExpressionError",
    "PlantDescription", "load", "loads", "Derivation", "derive",
    "plant_module", "law_module", "write_modules", "module_names", "import_generated", "report", "build",
]
