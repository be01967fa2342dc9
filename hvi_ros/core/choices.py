"""The check of a value that must be one of a fixed set of names, with its message."""

__all__ = ['require_choice']


def require_choice(name, value, choices):
    """
    Return ``value`` if it is one of ``choices``, else raise ``ValueError``.

    Parameters
    ----------
    name : str
        What the value is, for the message.
    value : object
        The value given.
    choices : iterable of str
        The accepted values, in the message's order.

    Returns
    -------
    object
        ``value``.

    """
    if value not in choices:
        raise ValueError(f'{name} must be one of {", ".join(choices)}, got {value!r}')
    return value
