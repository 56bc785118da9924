"""Typed serving errors: one code set for every transport (gRPC status names, verbatim over ZeroMQ)."""

from __future__ import annotations

import enum


class Code(enum.Enum):
    INVALID_ARGUMENT = "INVALID_ARGUMENT"  # malformed field, shape, dtype, non-finite value, size
    NOT_FOUND = "NOT_FOUND"  # unknown, ended or expired session
    FAILED_PRECONDITION = "FAILED_PRECONDITION"  # stale sequence, push before start / after last block
    RESOURCE_EXHAUSTED = "RESOURCE_EXHAUSTED"  # too many sessions, message too large
    UNAVAILABLE = "UNAVAILABLE"  # draining or stopped: retry elsewhere / later
    UNAUTHENTICATED = "UNAUTHENTICATED"  # missing or wrong token
    DEADLINE_EXCEEDED = "DEADLINE_EXCEEDED"  # the caller's deadline passed before the model ran
    INTERNAL = "INTERNAL"  # a bug; the message never carries a traceback


class ServingError(Exception):
    """An error the client is meant to see: a code and a one-line message."""

    def __init__(self, code: Code, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message

    def __repr__(self) -> str:
        return f"ServingError({self.code.value}, {self.message!r})"


def invalid(message: str) -> ServingError:
    return ServingError(Code.INVALID_ARGUMENT, message)


def precondition(message: str) -> ServingError:
    return ServingError(Code.FAILED_PRECONDITION, message)
