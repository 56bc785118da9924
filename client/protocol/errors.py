"""The one set of error codes (gRPC status names, used verbatim in ZeroMQ error replies) and the
exception that carries one. Server and client raise the same :class:`PolicyError`."""

from __future__ import annotations

import enum


class Code(str, enum.Enum):
    """A str enum: ``Code.NOT_FOUND == "NOT_FOUND"``, so codes compare equal to their wire names."""

    INVALID_ARGUMENT = "INVALID_ARGUMENT"  # malformed field, shape, dtype, non-finite value, size
    NOT_FOUND = "NOT_FOUND"  # unknown, ended or expired session
    FAILED_PRECONDITION = "FAILED_PRECONDITION"  # stale sequence, push before start / after last block
    RESOURCE_EXHAUSTED = "RESOURCE_EXHAUSTED"  # too many sessions, message too large
    UNAVAILABLE = "UNAVAILABLE"  # draining or stopped: retry elsewhere / later
    UNAUTHENTICATED = "UNAUTHENTICATED"  # missing or wrong token
    PERMISSION_DENIED = "PERMISSION_DENIED"  # the session belongs to another principal
    DEADLINE_EXCEEDED = "DEADLINE_EXCEEDED"  # the caller's deadline passed before the model ran
    INTERNAL = "INTERNAL"  # a bug, or a reply the client cannot decode; never carries a traceback
    INCOMPATIBLE = "INCOMPATIBLE"  # client-side only: the server's model does not fit this robot

    def __str__(self) -> str:
        return self.value

    @classmethod
    def parse(cls, name: object) -> Code:
        """The code named ``name``; anything else a peer sends (e.g. gRPC's UNKNOWN) is INTERNAL."""
        try:
            return cls(name)
        except ValueError:
            return cls.INTERNAL


class PolicyError(Exception):
    """A failed policy call: ``code`` a :class:`Code`, ``message`` one line (never a traceback)."""

    def __init__(self, code: Code | str, message: str = "") -> None:
        code = Code.parse(code)
        super().__init__(f"{code.value}: {message}" if message else code.value)
        self.code, self.message = code, message

    @property
    def retryable(self) -> bool:
        """Worth repeating with the same sequence number (the server may answer from its cache)."""
        return self.code is Code.UNAVAILABLE

    def __repr__(self) -> str:
        return f"PolicyError({self.code.value}, {self.message!r})"


def invalid(message: str) -> PolicyError:
    return PolicyError(Code.INVALID_ARGUMENT, message)


def precondition(message: str) -> PolicyError:
    return PolicyError(Code.FAILED_PRECONDITION, message)
