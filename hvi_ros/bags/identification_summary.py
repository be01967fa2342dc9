"""A short human summary of a bag identification, for ``hvi-identify`` and the node's log."""

from hvi_ros.bags.identify_bag import INPUT_DELAY_NOTE
from hvi_ros.core.identification.delay import DELAY_PAYS

__all__ = ['format_summary', 'format_verdict']

_ROWS = (('k_v', 'um/V'), ('A', 'um/V'), ('beta', 'um^(1-n)/V'), ('gamma', 'um^(1-n)/V'),
         ('n', '-'), ('y0', 'um'))
_UNITS = dict(_ROWS, z0='um')


def _micrometre_units(params):
    shape = 1e-6 ** (params.n - 1.0)
    return {'k_v': params.k_v * 1e6, 'A': params.A * 1e6, 'beta': params.beta * shape,
            'gamma': params.gamma * shape, 'n': params.n, 'y0': params.y0 * 1e6}


def _um(value):
    return f'{value * 1e6:.4g} um'


def _intervals(check, params):
    """Return the 95 % half-widths in micrometre units, as text."""
    shape = 1e-6 ** (params.n - 1.0)
    scale = {'k_v': 1e6, 'A': 1e6, 'beta': shape, 'gamma': shape, 'n': 1.0, 'y0': 1e6,
             'z0': 1e6}
    return ', '.join(f'{name} +-{width * scale[name]:.2g} {_UNITS[name]}'.rstrip(' -')
                     for name, width in check.ci95.items())


def _rests(excitation):
    rests = excitation['rests']
    if not rests:
        return 'none'
    shown = [f'{rest["duration_s"]:.3f} s at {rest["voltage"]:.4g} V from '
             f'{rest["start_s"]:.3f} s' if rest['duration_s'] is not None else
             f'{rest["samples"]} samples at {rest["voltage"]:.4g} V from sample '
             f'{rest["start_sample"]}' for rest in rests[:3]]
    more = f' and {len(rests) - 3} more' if len(rests) > 3 else ''
    lead = (f' (a lead-in of {excitation["lead_in_s"]:.3f} s)'
            if excitation['lead_in_s'] else '')
    return '; '.join(shown) + more + lead


def _delay(scan):
    if scan is None:
        return 'not scanned (the fit is at the noise floor, or the data are noise)'
    rms, best = scan.rms_by_delay, scan.best
    table = (f'for 0 to {len(rms) - 1} samples: '
             + ', '.join(f'{value * 1e9:.4g}' for value in rms) + ' nm')
    if scan.samples:
        return (f'{scan.samples} samples, fitted and offered: fit RMS {_um(rms[0])} -> '
                f'{_um(rms[scan.samples])}, {1.0 - rms[scan.samples] / rms[0]:.0%} below no '
                f'delay ({table}); {INPUT_DELAY_NOTE}')
    if not best:
        return f'none pays: the fit is best with no delay ({table})'
    return (f'none pays: the best, {best} samples, is {1.0 - rms[best] / rms[0]:.1%} below no '
            f'delay, not the {DELAY_PAYS:.0%} needed ({table})')


def format_verdict(verdict):
    """
    Return the verdict and its measures as lines of text.

    Parameters
    ----------
    verdict : hvi_ros.core.identification.Verdict
        The verdict of an identification.

    Returns
    -------
    list of str
        ``verdict: ...``, then one line per measure.

    """
    fit, check = verdict.fit, verdict.identifiability
    correlated = ', '.join(f'{a}~{b} {r:+.3f}' for a, b, r in check.correlations) or 'none'
    monotone = verdict.monotonicity
    excitation = verdict.excitation
    units, line = verdict.units, verdict.line
    bounds = ', '.join(f'{name} on {bound:g}' for name, bound in check.at_bounds.items())
    lines = [
        f'verdict: {verdict.summary()}',
        f'  fit: RMS {_um(fit["rms_error_m"])} (settled loops {_um(fit["steady_rms_error_m"])})'
        f' = {fit["rms_of_span"]:.2%} of the {_um(fit["span_m"])} span; noise floor '
        f'{_um(fit["noise_floor_m"])}, RMS / noise {fit["rms_over_noise"]:.3g}',
        f'  identifiability of the fitted model: {"yes" if check.identifiable else "NO"}; '
        f'undetermined: {", ".join(check.undetermined) or "none"}; on bounds: '
        f'{bounds or "none"}; Jacobian condition {check.condition:.3g}; correlated '
        f'(|r| >= 0.99): {correlated}',
        f'  95 % intervals: {_intervals(check, verdict.judged)}',
        f'  monotone: {"yes" if monotone["monotone"] else "NO"}, smallest slope '
        f'{monotone["min_slope"] * 1e6:.4g} um/V over {monotone["voltage_min"]:.4g} to '
        f'{monotone["voltage_max"]:.4g} V',
        f'  excitation: {excitation["voltage_min"]:.4g} to {excitation["voltage_max"]:.4g} V, '
        f'{excitation["reversals"]} reversals, both signals over '
        f'{excitation["overlap_fraction"]:.0%} of the record',
        f'  rests: {_rests(excitation)}',
        f'  straight line: k_v = {line.k_v * 1e6:.5g} +-{line.ci95_k_v * 1e6:.2g} um/V, y0 = '
        f'{_um(line.y0)} +-{_um(line.ci95_y0)}, RMS {_um(line.rms_error_m)}',
        f'  initial state: z0 = {_um(verdict.z0)} at {verdict.v_start:.4g} V',
        f'  input delay: {_delay(verdict.delay)}',
        '  units: ' + ('plausible' if units.plausible else 'NOT plausible: '
                       + '; '.join(units.problems) + (f'; {units.likely}' if units.likely
                                                      else '')),
    ]
    lines += [f'  warning: {warning}' for warning in verdict.warnings]
    return lines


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
        The data, both methods' results, the choice, the verdict and the files.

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
    verdict = identification.verdict
    lines.append(f'chosen: {report.chosen} ({report.reason})')
    offered = 'offered' if verdict.accepted else 'refused'
    lines.append(f'SI ({offered}): ' + ', '.join(
        f'{name}={value!r}' for name, value in verdict.params.to_dict().items())
        + f', z0={verdict.z0!r}')
    lines += format_verdict(verdict)
    lines += [f'wrote {path}' for path in written]
    return '\n'.join(lines)
