"""Every LeafSystem of ``systems/`` documents its ports in a ``.. pydrake_system::`` block of its
class docstring (the format of pydrake's own Python systems), and the block matches the ports
the constructor declares: the same names in the same order. Systems with conditional ports are
built in the configuration that declares them."""
import importlib
import inspect
import pkgutil

import pytest
from pydrake.systems.framework import LeafSystem

import systems
from tests._system_cases import FACTORIES


def parse_pydrake_system(doc: str) -> dict:
    """The ``.. pydrake_system::`` block of ``doc`` as {"name": str, "input_ports": [...],
    "output_ports": [...]} (missing port lists are empty). The block is the lines indented
    deeper than the directive after it."""
    lines = (doc or "").expandtabs().splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == ".. pydrake_system::"]
    if len(starts) != 1:
        raise ValueError(f"expected one '.. pydrake_system::' block, found {len(starts)}")
    indent = len(lines[starts[0]]) - len(lines[starts[0]].lstrip())
    out = {"name": None, "input_ports": [], "output_ports": []}
    key = None
    for line in lines[starts[0] + 1:]:
        text = line.strip()
        if not text:
            continue
        if len(line) - len(line.lstrip()) <= indent:
            break
        if text.startswith("name:"):
            out["name"], key = text[len("name:"):].strip(), None
        elif text in ("input_ports:", "output_ports:"):
            key = text[:-1]
        elif text.startswith("- ") and key is not None:
            out[key].append(text[2:].strip())
        else:
            raise ValueError(f"unexpected line in the pydrake_system block: {text!r}")
    return out


def _port_names(system):
    return ([system.get_input_port(i).get_name() for i in range(system.num_input_ports())],
            [system.get_output_port(i).get_name() for i in range(system.num_output_ports())])


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_docstring_lists_the_declared_ports(name):
    system = FACTORIES[name]()
    assert type(system).__name__ == name
    block = parse_pydrake_system(type(system).__doc__)
    inputs, outputs = _port_names(system)
    assert block["name"] == name
    assert block["input_ports"] == inputs
    assert block["output_ports"] == outputs


def test_every_leaf_system_of_systems_is_covered():
    """A new LeafSystem anywhere in ``systems/`` needs a factory above (private bases such as
    ``_GainController`` are skipped: their concrete subclasses document the ports)."""
    found = set()
    for info in pkgutil.walk_packages(systems.__path__, "systems."):
        mod = importlib.import_module(info.name)
        found |= {cls.__name__ for _, cls in inspect.getmembers(mod, inspect.isclass)
                  if issubclass(cls, LeafSystem) and cls.__module__ == mod.__name__
                  and not cls.__name__.startswith("_")}
    assert found == set(FACTORIES)


def test_parser_reads_the_block_and_rejects_a_renamed_port():
    doc = """Summary.

    .. pydrake_system::

        name: Demo
        input_ports:
        - u
        output_ports:
        - y
        - z

    Prose.
    """
    assert parse_pydrake_system(doc) == {"name": "Demo", "input_ports": ["u"], "output_ports": ["y", "z"]}
    assert parse_pydrake_system(doc.replace("- u\n", "")) == {"name": "Demo", "input_ports": [],
                                                              "output_ports": ["y", "z"]}
    with pytest.raises(ValueError, match="one"):
        parse_pydrake_system("no block")

    class Renamed(LeafSystem):
        __doc__ = doc.replace("Demo", "Renamed")

        def __init__(self):
            super().__init__()
            self.DeclareVectorInputPort("u", 1)
            self.DeclareVectorOutputPort("y", 1, lambda c, o: None)
            self.DeclareVectorOutputPort("w", 1, lambda c, o: None)  # documented as "z"

    block = parse_pydrake_system(Renamed.__doc__)
    inputs, outputs = _port_names(Renamed())
    assert block["input_ports"] == inputs and block["output_ports"] != outputs
