"""The decoders by name (``vpush decode --models``): the paper's MJMPC and its rivals, each behind
:class:`~.interface.Decoder`.

``mjmpc``: :class:`~.mjmpc_decoder.MJMPC` (``t_f``, s); ``pd``: :class:`~.rivals.pd.PD`
(``omega_n``, rad/s); ``lqr``: :class:`~.rivals.lqr.LQR` (``rho``, -); ``first_order``:
:class:`~.rivals.first_order.FirstOrder` (``tau``, s). :data:`MODELS` names them without importing
them (the command line checks its option before anything runs).
"""

from __future__ import annotations

from ..errors import ParameterError
from .params import DecoderParams

__all__ = ["MODELS", "check_models", "decoder", "decoders"]

#: The registered decoders' names, the MJMPC first.
MODELS = ("mjmpc", "pd", "lqr", "first_order")


def check_models(names) -> tuple[str, ...]:
    """``names`` (an iterable of decoder names) as a tuple, once each, in order; a
    :class:`~vpush_lib.errors.ParameterError` names the unknown ones and the known ones."""
    names = tuple(str(n).strip() for n in names)
    unknown = [n for n in names if n not in MODELS]
    if unknown or not names:
        raise ParameterError(f"unknown decoder model(s) {unknown or '(none given)'}: known models are "
                             + ", ".join(MODELS))
    return tuple(dict.fromkeys(names))


def decoder(name: str, params: DecoderParams = DecoderParams()):
    """The decoder registered as ``name``, with ``params``."""
    (name,) = check_models([name])
    if name == "mjmpc":
        from .mjmpc_decoder import MJMPC

        return MJMPC(params)
    from . import rivals

    return {"pd": rivals.PD, "lqr": rivals.LQR, "first_order": rivals.FirstOrder}[name](params)


def decoders(names, params: DecoderParams = DecoderParams()) -> dict:
    """``{name: decoder}`` of :func:`check_models`'s names, with ``params``."""
    return {n: decoder(n, params) for n in check_models(names)}
