"""What a planner knows of a site: the proxy mesh (proxy), the safety surface SDSM (sdsm, rasterise), both loaded together (build)."""
