"""
A short human summary of a bag identification, for the terminal and the log.

Shared by ``hvi-identify`` and the identification node.
"""

__all__ = ['format_summary']

_ROWS = (('k_v', 'um/V'), ('A', 'um/V'), ('beta', 'um^(1-n)/V'), ('gamma', 'um^(1-n)/V'),
         ('n', '-'), ('y0', 'um'))


def _micrometre_units(params):
    shape = 1e-6 ** (params.n - 1.0)
    return {'k_v': params.k_v * 1e6, 'A': params.A * 1e6, 'beta': params.beta * shape,
            'gamma': params.gamma * shape, 'n': params.n, 'y0': params.y0 * 1e6}


def format_summary(identification, written=()):
    """
    Return a short human summary of a bag identification.

    Parameters
    ----------
    identification : BagIdentification
        The result of ``identify_bag``.
    written : sequence of pathlib.Path, optional
        Files that were written.

    Returns
    -------
    str
        Lines of text: the data used, both methods' parameters in
        micrometre units with their fit errors, the chosen parameters in SI
        units, and the files written.

    """
    report = identification.report
    results = [('paper', report.paper), ('nls', report.nls)]
    lines = [
        f'{identification.source}: {identification.n_samples} samples over '
        f'{identification.time_span_s:.3f} s, {identification.voltage_topic} -> '
        f'{identification.displacement_topic}',
        f'non-finite samples dropped: {identification.dropped_voltage} voltage, '
        f'{identification.dropped_displacement} displacement',
        f'{"":20}' + ''.join(f'{name:>16}' for name, _ in results),
    ]
    values = {name: _micrometre_units(result.params) for name, result in results if result}
    for key, unit in _ROWS:
        cells = ''.join(f'{values[name][key]:16.6g}' if name in values else f'{"-":>16}'
                        for name, _ in results)
        lines.append(f'{key + " [" + unit + "]":20}{cells}')
    for label, field in (('rms error [um]', 'rms_error_m'), ('max error [um]', 'max_error_m')):
        cells = ''.join(f'{getattr(result, field) * 1e6:16.4g}' if result else f'{"-":>16}'
                        for _, result in results)
        lines.append(f'{label:20}{cells}')
    lines.append(f'{"monotone":20}' + ''.join(
        f'{("yes" if result.monotone else "NO") if result else "-":>16}'
        for _, result in results))
    chosen = report.result.params
    lines.append(f'chosen: {report.chosen} ({report.reason})')
    lines.append('SI: ' + ', '.join(f'{name}={value!r}'
                                    for name, value in chosen.to_dict().items()))
    lines += [f'wrote {path}' for path in written]
    return '\n'.join(lines)
