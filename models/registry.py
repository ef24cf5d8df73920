"""A registry of named things: one per kind (planners, controllers, vehicles, scenarios).

Every list of names that the scenario reader, the command line and the help texts show
is derived from a :class:`Registry`, so adding an entry in one place is enough. An entry
holds its value or a loader that makes the value when first asked (so that heavy
modules load only when used), and a one-line summary. A registry may also read entries
from an entry-point group of the installed distributions (``uavsim.planners``): other
packages then add names without editing this project.

Pure Python; no PyBullet.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import metadata
from typing import Generic, TypeVar

__all__ = ["Registry", "RegistryEntry", "UnknownNameError"]

T = TypeVar("T")


class UnknownNameError(KeyError, ValueError):
    """A name that is not registered; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


@dataclass
class RegistryEntry(Generic[T]):
    """One registered name."""

    #: The name users type.
    name: str
    #: One line for help texts and ``uavsim list``.
    summary: str
    #: ``"built-in"``, ``"code"`` (registered at run time) or the entry point's distribution.
    source: str
    _loader: Callable[[], T] | None = None
    _value: T | None = None
    _loaded: bool = False

    @property
    def value(self) -> T:
        """The registered value (loaded on first use)."""
        if not self._loaded:
            assert self._loader is not None
            self._value = self._loader()
            self._loaded = True
        return self._value  # type: ignore[return-value]


class Registry(Generic[T]):
    """Names of one kind and what they stand for.

    Parameters
    ----------
    kind : str
        What the names are, for messages (``"planner"``).
    entry_point_group : str, optional
        Entry-point group read (once, when a name is first looked up) for entries of
        other distributions; an entry point's object is the value, after ``adapt``.
    adapt : callable, optional
        Turns what an entry point loads into a value of this registry.
    """

    def __init__(
        self,
        kind: str,
        entry_point_group: str | None = None,
        adapt: Callable[[object], T] | None = None,
    ) -> None:
        self.kind = kind
        self.entry_point_group = entry_point_group
        self._adapt = adapt
        self._entries: dict[str, RegistryEntry[T]] = {}
        self._plugins_read = entry_point_group is None

    def register(
        self,
        name: str,
        value: T | None = None,
        *,
        loader: Callable[[], T] | None = None,
        summary: str = "",
        source: str = "code",
        replace: bool = False,
    ) -> None:
        """Add ``name``, with its value or a ``loader`` that makes it.

        Raises
        ------
        ValueError
            An empty or malformed name, both or neither of ``value`` and ``loader``,
            or a name taken (unless ``replace``).
        """
        if not isinstance(name, str) or not name or name != name.strip() or " " in name:
            raise ValueError(f"name: a {self.kind} name must be a non-empty word, got {name!r}")
        if (value is None) == (loader is None):
            raise ValueError(f"{self.kind} {name!r}: give exactly one of value and loader")
        self._read_plugins()
        if name in self._entries and not replace:
            raise ValueError(
                f"{self.kind} {name!r} is already registered "
                f"({self._entries[name].source}); pass replace=True to replace it"
            )
        entry: RegistryEntry[T] = RegistryEntry(name, summary, source, loader)
        if value is not None:
            entry._value = value
            entry._loaded = True
        self._entries[name] = entry

    def unregister(self, name: str) -> None:
        """Remove ``name`` (unknown names are ignored)."""
        self._entries.pop(name, None)

    def _read_plugins(self) -> None:
        if self._plugins_read:
            return
        self._plugins_read = True
        assert self.entry_point_group is not None
        for ep in metadata.entry_points(group=self.entry_point_group):
            if ep.name in self._entries:
                continue  # a built-in or code registration wins over a plug-in
            dist = getattr(ep, "dist", None)
            source = f"plug-in {dist.name}" if dist is not None else "plug-in"
            load: Callable[[], T] = ep.load
            if self._adapt is not None:
                # the defaults bind this loop's entry point (a closure would see the last)
                def adapted(
                    ep: metadata.EntryPoint = ep, adapt: Callable[[object], T] = self._adapt
                ) -> T:
                    return adapt(ep.load())

                load = adapted
            self._entries[ep.name] = RegistryEntry(ep.name, "", source, load)

    def entry(self, name: str) -> RegistryEntry[T]:
        """The entry of ``name``.

        Raises
        ------
        UnknownNameError
            ``"unknown planner 'x'; known: a, b, c"``.
        """
        self._read_plugins()
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(self.names())
            raise UnknownNameError(f"unknown {self.kind} {name!r}; known: {known}") from None

    def get(self, name: str) -> T:
        """The value registered under ``name`` (see :meth:`entry`)."""
        return self.entry(name).value

    def __getitem__(self, name: str) -> T:
        return self.get(name)

    def names(self) -> tuple[str, ...]:
        """Every name: built-ins in registration order, then the others."""
        self._read_plugins()
        return tuple(self._entries)

    def values(self) -> list[T]:
        """Every value, in :meth:`names` order (loads them all)."""
        return [self.get(n) for n in self.names()]

    def items(self) -> list[tuple[str, T]]:
        """``(name, value)`` pairs, in :meth:`names` order (loads them all)."""
        return [(n, self.get(n)) for n in self.names()]

    def __contains__(self, name: object) -> bool:
        self._read_plugins()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())
