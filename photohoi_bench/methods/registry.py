"""The registry of methods under test (PhotoHOI, its ablations, baseline re-implementations).

Entries are lazy ``"module:attr"`` strings (a :class:`~photohoi_bench.methods.contract.Method`
subclass) so that listing methods imports no model code. Later issues register ``photohoi-v1``
and the ablations here; ``baselines/`` registers its own.

- ``heuristic-grasp-v1``: the harness's reference (planner trajectory + geometric power grasp).
  It is not a published method; it exists so that the protocol runs end to end and its numbers
  calibrate what "a simple, physically sensible grasp" scores.
"""

from __future__ import annotations

from photohoi_bench.core.registry import Registry

METHODS: Registry = Registry("method")
METHODS.register(
    "heuristic-grasp-v1",
    "photohoi_bench.methods.heuristic:HeuristicGraspMethod",
    kind="reference",
    published=False,
    description="harness reference, not a published method: planner trajectory + geometric side power grasp",
)

# Reference re-implementations of the paper's baselines (issue #8; baselines/reference/): the core
# idea of each, trained on this project's data, never the published models.
METHODS.register("graspd-ref", "baselines.reference.graspd:GraspDRef", kind="baseline-reference", published=False,
                 description="reference re-implementation of Grasp'D's core idea (not the published model): "
                             "differentiable contact-rich grasp optimisation, no learned prior; naive object path")
METHODS.register("diffh2o-ref", "baselines.reference.diffh2o:DiffH2ORef", kind="baseline-reference", published=False,
                 description="reference re-implementation of DiffH2O's core idea (not the published model): "
                             "grasp diffusion conditioned on object geometry and action; naive object path")
METHODS.register("text2hoi-ref", "baselines.reference.text2hoi:Text2HOIRef", kind="baseline-reference", published=False,
                 description="reference re-implementation of Text2HOI's core idea (not the published model): "
                             "action-conditioned contact map, then direct hand regression; naive object path")
METHODS.register("openhoi-ref", "baselines.reference.openhoi:OpenHOIRef", kind="baseline-reference", published=False,
                 description="reference re-implementation of OpenHOI's core idea (not the published model): "
                             "affordance-grounded grasp diffusion + physical refinement; planner trajectory")
#: a version whose successor is registered: kept so that its reports reproduce, left out of the
#: demo's default run (current_methods)
SUPERSEDED_BY = {
    "photohoi-v1": "photohoi-v2", "photohoi-v2": "photohoi-v3", "photohoi-v3": "photohoi-v4",
    "photohoi-v4": "photohoi-v5", "photohoi-v5": "photohoi-v6", "photohoi-v6": "photohoi-v7", "photohoi-v7": "photohoi-v8",
    "photohoi-no-contact-prior": "photohoi-v4-no-contact-prior", "photohoi-no-hand-prior": "photohoi-v4-no-hand-prior",
    "photohoi-no-latent-opt": "photohoi-v4-no-latent-opt",
    "photohoi-v4-no-contact-prior": "photohoi-v6-no-contact-prior",
    "photohoi-v4-no-hand-prior": "photohoi-v6-no-hand-prior", "photohoi-v4-no-latent-opt": "photohoi-v6-no-latent-opt",
    "photohoi-v6-no-contact-prior": "photohoi-v7-no-contact-prior",
    "photohoi-v6-no-hand-prior": "photohoi-v7-no-hand-prior", "photohoi-v6-no-latent-opt": "photohoi-v7-no-latent-opt",
    "photohoi-v7-no-contact-prior": "photohoi-v8-no-contact-prior",
    "photohoi-v7-no-hand-prior": "photohoi-v8-no-hand-prior", "photohoi-v7-no-latent-opt": "photohoi-v8-no-latent-opt",
    "track-ref": "track-ref-v2", "track-ref-v2": "track-ref-v3", "track-ref-v3": "track-ref-v4",
    "track-ref-v4": "track-ref-v5",
}
for _name, _cls, _kind, _desc in (
    ("photohoi-v1", "PhotoHOIMethod", "photohoi",
     "PhotoHOI: contact prior -> grasp prior -> latent optimisation -> approach and manipulation"),
    ("photohoi-v2", "PhotoHOIV2", "photohoi",
     "photohoi-v1's method with priors trained on the larger out/grasps-v2 data set (its first 500 shapes)"),
    ("photohoi-v3", "PhotoHOIV3", "photohoi",
     "photohoi-v1's method with priors trained on out/grasps-v2 extended to 800 shapes"),
    ("photohoi-v4", "PhotoHOIV4", "photohoi",
     "photohoi-v3's priors with diverse samples, opposition/palm/clearance energy additions, selection by "
     "grasp closure and the planned path, and an open-hand approach whose digits touch at once"),
    ("photohoi-v5", "PhotoHOIV5", "photohoi",
     "photohoi-v4 whose open hand at the grasp must be clear of the scene and whose release and retreat "
     "are planned against it (v4's sequence wherever v4's was already clear)"),
    ("photohoi-v6", "PhotoHOIV6", "photohoi",
     "photohoi-v5 with geometric palm wraps among the candidates, ranked first where feasible (the priors' "
     "candidates for what cannot be wrapped)"),
    ("photohoi-v7", "PhotoHOIV7", "photohoi",
     "photohoi-v6 with wrists spread round the object as extra starts of the latent optimisation where nothing "
     "can be wrapped (no power placement)"),
    ("photohoi-v8", "PhotoHOIV8", "photohoi",
     "photohoi-v7 whose palm wraps stop on the hand itself too (no digit through the palm or the thumb through "
     "the fingers)"),
    ("photohoi-v8-no-contact-prior", "PhotoHOIV8NoContactPrior", "ablation",
     "photohoi-v8's ablation: uniform contact maps in place of the contact prior"),
    ("photohoi-v8-no-hand-prior", "PhotoHOIV8NoHandPrior", "ablation",
     "photohoi-v8's ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)"),
    ("photohoi-v8-no-latent-opt", "PhotoHOIV8NoLatentOpt", "ablation",
     "photohoi-v8's ablation: direct articulation optimisation in place of latent optimisation"),
    ("photohoi-v7-no-contact-prior", "PhotoHOIV7NoContactPrior", "ablation",
     "photohoi-v7's ablation: uniform contact maps in place of the contact prior"),
    ("photohoi-v7-no-hand-prior", "PhotoHOIV7NoHandPrior", "ablation",
     "photohoi-v7's ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)"),
    ("photohoi-v7-no-latent-opt", "PhotoHOIV7NoLatentOpt", "ablation",
     "photohoi-v7's ablation: direct articulation optimisation in place of latent optimisation"),
    ("photohoi-v6-no-contact-prior", "PhotoHOIV6NoContactPrior", "ablation",
     "photohoi-v6's ablation: uniform contact maps in place of the contact prior"),
    ("photohoi-v6-no-hand-prior", "PhotoHOIV6NoHandPrior", "ablation",
     "photohoi-v6's ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)"),
    ("photohoi-v6-no-latent-opt", "PhotoHOIV6NoLatentOpt", "ablation",
     "photohoi-v6's ablation: direct articulation optimisation in place of latent optimisation"),
    ("photohoi-v4-no-contact-prior", "PhotoHOIV4NoContactPrior", "ablation",
     "photohoi-v4's ablation: uniform contact maps in place of the contact prior"),
    ("photohoi-v4-no-hand-prior", "PhotoHOIV4NoHandPrior", "ablation",
     "photohoi-v4's ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)"),
    ("photohoi-v4-no-latent-opt", "PhotoHOIV4NoLatentOpt", "ablation",
     "photohoi-v4's ablation: direct articulation optimisation in place of latent optimisation"),
    ("photohoi-no-contact-prior", "PhotoHOINoContactPrior", "ablation",
     "ablation: a uniform contact map in place of the contact prior"),
    ("photohoi-no-hand-prior", "PhotoHOINoHandPrior", "ablation",
     "ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)"),
    ("photohoi-no-latent-opt", "PhotoHOINoLatentOpt", "ablation",
     "ablation: direct articulation optimisation in place of latent optimisation"),
):
    METHODS.register(_name, f"photohoi_bench.methods.photohoi.method:{_cls}", kind=_kind,
                     published=False, description=_desc,
                     **({"superseded_by": SUPERSEDED_BY[_name]} if _name in SUPERSEDED_BY else {}))

# Physics policies (issue #21; methods/policy.py): judged in the trial's environment, not replayed.
METHODS.register("track-ref", "photohoi_bench.methods.track_ref:TrackRef", kind="policy", published=False,
                 superseded_by=SUPERSEDED_BY["track-ref"],
                 description="harness reference policy, not a published method: photohoi-v2's sequence executed "
                             "closed-loop (wrist corrected from the observed object, fingers closing on contact)")
METHODS.register("track-ref-v2", "photohoi_bench.methods.track_ref:TrackRefV2", kind="policy", published=False,
                 superseded_by=SUPERSEDED_BY["track-ref-v2"],
                 description="harness reference policy: track-ref's executor on photohoi-v4's sequence (the best "
                             "PhotoHOI under judge-v2)")
METHODS.register("track-ref-v3", "photohoi_bench.methods.track_ref:TrackRefV3", kind="policy", published=False,
                 superseded_by=SUPERSEDED_BY["track-ref-v3"],
                 description="harness reference policy: track-ref's executor on photohoi-v6's sequence (the best "
                             "PhotoHOI under judge-v2.1)")
METHODS.register("track-ref-v4", "photohoi_bench.methods.track_ref:TrackRefV4", kind="policy", published=False,
                 superseded_by=SUPERSEDED_BY["track-ref-v4"],
                 description="harness reference policy: track-ref's executor on photohoi-v7's sequence (the best "
                             "PhotoHOI under judge-v2.1, composed over the 2,000 trials)")
METHODS.register("track-ref-v5", "photohoi_bench.methods.track_ref:TrackRefV5", kind="policy", published=False,
                 description="harness reference policy: track-ref's executor on photohoi-v8's sequence (the best "
                             "PhotoHOI under judge-v2.1, one run of the 2,000 trials)")


def current_methods() -> list[str]:
    """The registered methods no later version supersedes (``superseded_by`` in their metadata):
    the reference, the baselines, the newest PhotoHOI with its ablations, the newest policy."""
    return [m for m in METHODS.names() if "superseded_by" not in METHODS.metadata(m)]
