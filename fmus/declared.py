"""What a project FMU is, declared once: :class:`FmuDeclaration`, and the FMU class behaviour they share.

Every project FMU is one :class:`FmuDeclaration` in its plant's ``declared.py``
(``fmus/cart_pendulum/declared.py``, ``fmus/quadcopter/declared.py``; FMUs of no plant:
``fmus/sources/declared.py``): its name, the model description's description, its adapter
factory and arguments, its default experiment and the FMI versions it is built for.
:mod:`fmus.build` renders each FMU's script from them and one template,
``fmus/templates/fmu.py``: a plain class that names its declaration and inherits its
behaviour from :class:`Declared` (``fmus.fmi.Declared``, ``fmus.fmi3.Declared``).

A class, not a copied body, because both packages' loaders allow it (read in their sources
and tried with probe FMUs):

- pythonfmu3 0.3 finds the class by the first line matching ``class Name(...Fmi3Slave...):``,
  so the script's class names ``Fmi3Slave`` among its bases, after the behaviour.
- pythonfmu 0.7 finds the class in the script's namespace by its MRO, and at every
  instantiation runs the script once more and releases one reference to the script module's
  dict that it never took; what keeps the dict alive is the reference each function of the
  script's classes holds, since pythonfmu never frees the class objects of that extra run.
  So the script's class must define a function of its own: the template's ``__init__``. A
  probe subclass without one segfaulted in its first instantiate-free cycle (the dict freed
  under the module); with one, the dict's reference count stayed at 3 over 8 cycles
  (tests/test_fmu_lifecycle.py checks that it never falls).

Nothing here imports pythonfmu or pythonfmu3: an FMU carries only one of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

from fmus.slave import Kit

__all__ = ["AUTHOR", "FmuDeclaration", "Declared", "catalogue"]

AUTHOR = "nstsmc-cosim"
"""The model description's author of the project FMUs."""


@dataclass(frozen=True)
class FmuDeclaration:
    """One project FMU: everything its script and its model description's header say.

    The adapter is built as ``adapter(slave, kit, *arguments)`` in the FMU class's ``__init__``
    (``kit``: :data:`fmus.fmi.FMI2` or :data:`fmus.fmi3.FMI3`); it registers the variables and
    has ``initialize()`` (exitInitializationMode) and ``step(t, h)`` (doStep).
    """

    name: str  # the class, the model identifier and the file name <name>.fmu
    description: str  # the model description's description
    summary: str  # the FMU class's docstring: what it does, how it samples
    adapter: Callable[..., Any]
    arguments: tuple[Any, ...] = ()
    stop_time: float = 10.0  # [s] default experiment
    step_size: float = 1e-3  # [s] default experiment
    fmi_versions: tuple[str, ...] = ("2.0",)
    author: str = AUTHOR

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or not self.name[0].isupper():
            raise ValueError(f"FMU name: expected a class name (an identifier starting upper-case), received "
                             f"{self.name!r}")
        if not self.stop_time > 0.0 or not 0.0 < self.step_size <= self.stop_time:
            raise ValueError(f"FMU {self.name}: expected 0 < step_size <= stop_time, received step_size "
                             f"{self.step_size!r}, stop_time {self.stop_time!r}")
        unknown = sorted(set(self.fmi_versions) - {"2.0", "3.0"})
        if not self.fmi_versions or unknown:
            raise ValueError(f"FMU {self.name}: expected FMI versions among 2.0, 3.0, received {self.fmi_versions!r}")


def catalogue(*declarations: FmuDeclaration) -> Mapping[str, FmuDeclaration]:
    """Name -> declaration of a plant's FMUs (its ``declared.FMUS``), in the order given.

    Raises:
        ValueError: two declarations of one name.
    """
    found: dict[str, FmuDeclaration] = {}
    for declaration in declarations:
        if declaration.name in found:
            raise ValueError(f"FMU {declaration.name}: expected one declaration, received two; rename one")
        found[declaration.name] = declaration
    return found


class Declared:
    """The behaviour every project FMU class inherits, before pythonfmu's (pythonfmu3's) slave class.

    The FMU class sets :attr:`declaration`; :attr:`kit` and the version's hooks come from
    ``fmus.fmi.Declared`` or ``fmus.fmi3.Declared``. In ``__init__``: the header of the model
    description (author, description, default experiment) from the declaration, the version's
    set-up (:meth:`_before_adapter`), then the adapter, which registers the variables.
    """

    declaration: ClassVar[FmuDeclaration]
    kit: ClassVar[Kit]
    experiment: ClassVar[Callable[..., Any]]  # the package's DefaultExperiment

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        declared = self.declaration
        # Both packages' __init__ have just set these to None on the instance; their to_xml reads them there.
        self.author = declared.author
        self.description = declared.description
        self.default_experiment = self.experiment(start_time=0.0, stop_time=declared.stop_time,
                                                  step_size=declared.step_size)
        self._before_adapter(kwargs)
        self._adapter = declared.adapter(self, self.kit, *declared.arguments)

    def _before_adapter(self, options: Mapping[str, Any]) -> None:
        """What the FMI version sets up before the adapter registers its variables (``options``: pythonfmu's)."""

    def setup_experiment(self, start_time: float, *_rest: Any) -> None:
        """The experiment's start time, for an adapter that asks for it (``start(t0)``: a source's first output)."""
        start = getattr(self._adapter, "start", None)
        if start is not None:
            start(start_time)

    def exit_initialization_mode(self) -> None:
        self._adapter.initialize()

    def do_step(self, current_time: float, step_size: float) -> bool:
        return self._adapter.step(current_time, step_size)
