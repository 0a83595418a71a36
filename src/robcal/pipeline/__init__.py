"""One calibration pipeline, in stages of one idea each.

``options`` (how a run goes), ``build`` (a part's data as its problem), ``prepare`` (the checks
and the validation split), ``fit`` (identifiability, the fit, the baseline, screening),
``validate`` (the baselines and the verdict on unseen rows), ``curve`` (the prior-strength
curve) and ``assess`` (determination, plausibility, adequacy, structure, predicted accuracy,
warnings). :func:`robcal.calibration.calibrate` runs them on one file and
:func:`robcal.campaign.calibrate_campaign` on a campaign of parts; neither prints.
"""
