"""mcss_core.errors.ErrorCode (pure side) and mcss_msgs/ErrorCode (wire side) agree one to one."""
from mcss_msgs.msg import ErrorCode as ErrorCodeMsg

from mcss_core.errors import ErrorCode


def test_error_codes_match_the_message_constants():
    wire = {name: getattr(ErrorCodeMsg, name) for name in dir(ErrorCodeMsg)
            if name.isupper() and isinstance(getattr(ErrorCodeMsg, name), int)}
    pure = {code.name: int(code) for code in ErrorCode}
    assert wire == pure
    assert {"NONE", "INVALID_GOAL", "START_OCCUPIED", "GOAL_OCCUPIED", "NO_VALID_PATH",
            "TENSION_INFEASIBLE", "TIMEOUT", "HARDWARE_FAULT", "CANCELED"} <= set(pure)
