"""The application layer, above the generic library: what the paper, the studies, the exposure and the
command line choose (``defaults``); ISO 5349-1 (``iso5349``), exposure at the handle (``exposure``),
absorber design (``optimise``, ``design_store``), parametric studies (``studies``), the paper's
reproduction and claims (``paper``, ``paper_claims``), the report (``report``), a plain simulation
(``simulate``) and figures drawn as tasks (``figures``)."""
