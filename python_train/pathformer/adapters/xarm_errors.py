"""Controller error and warning codes -> the text of the status message. The texts are the SDK's
own tables (xarm.core.config.x_code), so the adapter names a code exactly as UFactory's tools do.
"""
from __future__ import annotations

# SDK API return codes the adapter acts on (xarm.x3.code.APIState / UxbusState).
API_NOT_CONNECTED = -1
API_NOT_READY = -2
API_OUT_OF_RANGE = -8
UX_ERR_CODE = 1      # the reply's state byte says: controller error
UX_WAR_CODE = 2      # ... controller warning
UX_NOT_READY = 3     # ... state not ready (stopped, or motion not enabled)
UX_ERR_TOUT = 3      # (the SDK reuses small numbers; the adapter only tests for 0)


def _sdk_text(kind: str, code: int) -> str:
    try:
        from xarm.core.config import x_code
    except ImportError:                  # the SDK is a dependency; without it, the code alone
        return ""
    cls = x_code.ControllerError if kind == "error" else x_code.ControllerWarn
    try:
        info = cls(code)
        title = info.title["en"]
        desc = info.description["en"]
    except Exception:
        return ""
    return f"{title}. {desc}".strip(". ").strip() if desc else title


def describe_error(code: int) -> str:
    """'controller error C22: Self-Collision Error. The robot is about to ...'"""
    text = _sdk_text("error", code)
    return f"controller error C{code}" + (f": {text}" if text else "")


def describe_warning(code: int) -> str:
    text = _sdk_text("warning", code)
    return f"controller warning W{code}" + (f": {text}" if text else "")
