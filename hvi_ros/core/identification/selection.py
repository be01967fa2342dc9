"""Run both identification methods on a record and choose between them."""

from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV
from hvi_ros.core.identification.nls import identify_nls
from hvi_ros.core.identification.paper_method import identify_paper
from hvi_ros.core.identification.results import IdentificationError, IdentificationReport

__all__ = ['identify']


_METHODS = ('nls', 'paper')


def identify(v, y, method='nls', *, offset_run=None, max_dv=DEFAULT_MAX_DV, **nls_options):
    """
    Identify with both methods and choose: the fit, unless it fails or fits worse.

    Parameters
    ----------
    v, y : array_like
        Voltage [V] and displacement [m].
    method : {'nls', 'paper'}, optional
        Preferred method.
    offset_run, max_dv, **nls_options
        Second run for the paper's ``k_v``; sub-step [V]; options of ``identify_nls``.

    Returns
    -------
    IdentificationReport
        Both results and the choice, with its reason.

    """
    if method not in _METHODS:
        raise ValueError(f'method must be one of {", ".join(_METHODS)}, got {method!r}')
    paper = identify_paper(v, y, offset_run=offset_run, max_dv=max_dv)
    if method == 'paper':
        return IdentificationReport(paper=paper, nls=None, chosen='paper',
                                    reason='the paper method was requested')
    try:
        nls = identify_nls(v, y, paper.params, z0=paper.z0, max_dv=max_dv, **nls_options)
    except IdentificationError as error:
        return IdentificationReport(paper=paper, nls=None, chosen='paper',
                                    reason=f'{error}; falling back to the paper method')
    if not nls.rms_error_m <= paper.rms_error_m:
        return IdentificationReport(
            paper=paper, nls=nls, chosen='paper',
            reason=f'the nonlinear fit does not fit the whole record better than the paper '
                   f'estimate (RMS {nls.rms_error_m:.4g} m against {paper.rms_error_m:.4g} m)')
    return IdentificationReport(paper=paper, nls=nls, chosen='nls',
                                reason='the nonlinear fit has the smaller output error')
