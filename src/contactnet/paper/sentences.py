"""Every sentence of the paper's results and conclusions about Figs 4-8, quoted, with the rows
of the claims table that test it, or why it cannot be tested here.

A sentence is "tested" when every statement in it about the packings has a row; a sentence
whose only content is a cause, a mechanism, the layout of the figures or an assessment of the
method is "not testable", with the reason. The list is data for claims.json and the report; a
test checks that every row key named here exists in the table and every row is named here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class Sentence:
    """One sentence: where it is, its words, the claim rows that test it, or why none can."""

    where: str
    quote: str
    claims: tuple[str, ...] = ()
    not_testable: str = ""

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["claims"] = list(self.claims)
        return data


MECHANISM = ("a mechanism of formation: one final frame cannot show how it formed (it would need the "
             "filling's history)")

SENTENCES: tuple[Sentence, ...] = (
    Sentence("Results ¶1", "Distributions of the contact points obtained for the two shapes of the container and "
             "for the three filling methods are presented in Figs 4 to 8 – each figure contains four illustrations: ...",
             not_testable="describes the layout of the figures, not the packings"),
    Sentence("Results ¶2", "All distributions shown in Figs 4 to 8 present at the (φ, θ) plane a characteristic "
             "concentration of the contact points along the equator of the hypothetical sphere (θ = π/2).",
             ("equator_excess",)),
    Sentence("Results ¶2", "This signifies that a large portion of contacts take place at the equators of the particles "
             "parallel to the base of the container (...), which is a result of the ordering influence of the flat "
             "bottom of the container.", ("equator_excess",),
             "the cause (the flat bottom) would need a container without a flat floor; the portion is tested"),
    Sentence("Results ¶2", "The other areas of concentrations of contact points may be seen around the angle θ of "
             "approximately π/6 to 7π/36 and symmetrical concentration (at θ between 29π/36 and 5π/6).", ("bands",)),
    Sentence("Results ¶2", "These intervals correspond to the contact angles between particles when one particle is "
             "supported by three or four particles resting below in mutual contact on the flat surface – the "
             "arrangement typical of a crystal lattice.",
             not_testable="an explanation by geometry, not an observation: three supports in contact give "
                          "θ = 35.26° (inside the band), four in a square give 45° (outside it); the band's "
                          "peak position is reported by the bands row"),
    Sentence("Results ¶2", "The effects are clearly visible in Fig. 4, which presents the distribution of contact "
             "points in the case of the centrally filled cuboidal container.", ("ordering",)),
    Sentence("Results ¶2", "Here, the areas of dense concentrations of contacts are very regular both in directions "
             "of equal height (θ) as well as, which is even more pronounced, along the perpendicular direction (φ) "
             "where densifications of the contact points appear at constant distances (every π/12) (Fig. 4a).",
             ("bands", "azimuthal_order")),
    Sentence("Results ¶2", "Another strong densification might be seen in close vicinity of four points: (π/6, π/2); "
             "(5π/6, 3π/2) and symmetrical concentration (π/6, 3π/2); (5π/6, π/2).", ("strong_spots",)),
    Sentence("Results ¶2", "A similar pattern might be observed in the contact force distribution (Fig. 4d).",
             ("forces_at_concentrations", "force_density")),
    Sentence("Results ¶2", "The highest values of the contact forces correspond very well with the concentrations of "
             "contact normals (at the equator, with a constant repetitive angle of approximately π/12).",
             ("forces_at_concentrations",)),
    Sentence("Results ¶2", "Another characteristic effect which might be observed are the four circles having a "
             "radius of π/3 with centres at the equator and horizontal angles (φ equal to π/2, π, 3π/2 and 2π).",
             ("circles",)),
    Sentence("Results ¶2", "This pattern may be obtained when the sphere is supported by two others remaining in "
             "contact and rotates clockwise or anticlockwise without changing its distance to both particles.",
             not_testable=MECHANISM),
    Sentence("Results ¶2", "The centres of such circles tend to align with lines parallel to vertical walls.",
             ("circles",), "tested through the cuboid circles' fixed centres φ = kπ/2 (the wall directions)"),
    Sentence("Results ¶2", "Such an ordered configuration may be generated by centric filling where particles fall "
             "down one by one and could attain the positions of minimum energy without being disturbed by impacts "
             "with other particles falling simultaneously.",
             not_testable=MECHANISM + "; its premise (a slower drop orders more) is what the fill-settings sweep's "
                                      "centric drop rate varies (studies/paper_fill_settings.toml)"),
    Sentence("Results ¶3", "The configuration of the assembly generated in the same container using the in-volume "
             "filling method (Fig. 5) do not show such a high degree of ordering.", ("ordering",)),
    Sentence("Results ¶3", "The difference between these two cases is particularly pronounced on the bar plots for "
             "the two assemblies (Figs 4c and 5c).",
             not_testable="about which kind of plot shows the difference best, not about the packings"),
    Sentence("Results ¶3", "The concentrations of the contact points at the equator are still visible, but more "
             "dispersed than the regular pattern presented in Fig. 4.", ("equator_excess", "ordering")),
    Sentence("Results ¶3", "Contrary to the assembly generated by centric filling, no circles are visible in the case "
             "of deposit generated by in-volume filling.", ("circles",)),
    Sentence("Results ¶3", "On the other hand, straight vertical lines at (φ = π/2 and φ = 3π/2) became visible.",
             ("wall_lines", "wall_line_pairs")),
    Sentence("Results ¶3", "Densifications of distributions of the contact normals are accompanied by increased values "
             "of the contact forces.", ("force_density",)),
    Sentence("Results ¶3", "Centric filling resulted in a higher number of particles contacting along coplanar "
             "diameters creating the regular crystal structure (disturbed by the wall size equal 18.25 particle "
             "diameters), while in the case of in-volume filling a stronger influence of the walls was observed "
             "(vertical lines at approx. φ = π/2, π, 3π/2, 2π while in the case of centric filling only at approx. "
             "φ = π, 2π).", ("ordering", "wall_line_pairs"),
             "'disturbed by the wall size' would need other container widths; the rest is tested"),
    Sentence("Results ¶4", "The deposit formed in the cylindrical container has a more diffused contact network as "
             "there is no action of planar walls enforcing contacts in two perpendicular directions.",
             ("cylinder_more_diffuse", "wall_lines")),
    Sentence("Results ¶4", "In the case of centric filling (Fig. 6), the contacts concentrate at the equator at a "
             "regular distance of every 2π/3.", ("azimuthal_order",)),
    Sentence("Results ¶4", "Similar densifications might be observed at the lines at θ of approximately 7π/36 and "
             "27π/36 only and at the horizontal angle rotated by π/3 as compared to the densification at the "
             "equator.", ("bands", "band_spot_offset"),
             "27π/36 (135°) is presumably a misprint for 29π/36, the symmetric band; 'only' (no other lines) "
             "is not judged apart from the bands' contrast"),
    Sentence("Results ¶4", "Now only two circles are visible (basic and resulting from the symmetry).", ("circles",)),
    Sentence("Results ¶4", "The centres of these circles representing orientation of the structure of the assembly "
             "are not uniquely tied with the horizontal coordinates.", ("circles",),
             "the circles row takes each seed's centres from its own ring; that the orientation is arbitrary "
             "would need the spread of orientations over many seeds (3 cannot tell it from chance)"),
    Sentence("Results ¶4", "This effect reflects the fact that during filling, when the first layer on the plane "
             "surface of the floor is formed, particles orient themselves along an arbitrary horizontal direction "
             "determining further development of the structure.", not_testable=MECHANISM),
    Sentence("Results ¶4", "Unlike in the case of the cuboidal container, here the concentrations of contact forces "
             "do not perfectly follow the concentrations of the contact normals.", ("force_density",)),
    Sentence("Results ¶4", "Apart from the fairly regular pattern at the equator and the circles, the remaining "
             "distribution seems more dispersed.",
             not_testable="'more dispersed' names no reference (than what?), so no rule can decide it"),
    Sentence("Results ¶5", "The bedding in the in-volume filled cylindrical container (Fig. 7) shows the concentration "
             "of the contact normals at the equator as the result of the influence of the flat bottom.",
             ("equator_excess",)),
    Sentence("Results ¶5", "Weaker and more blurred lines of the concentrations of the contact points at θ of "
             "approximately π/6 and 5π/6 and an additional line at θ of approximately 7π/36 with more aggregated "
             "densification of the contact points are observed.", ("bands", "band_strength"),
             "'more blurred' (a width) and the separate line at 7π/36 (35°, inside the tested band 30°-36°) "
             "are not judged apart"),
    Sentence("Results ¶5", "No characteristic circles are formed.", ("circles",)),
    Sentence("Results ¶5", "The distribution of contact forces present a chaotic pattern, apart from the increase in "
             "the values at the equator and their concentrations (with no increase in the values) around the lines "
             "corresponding to crystal lattice (Fig. 7c).", ("forces_at_concentrations", "force_density")),
    Sentence("Results ¶6", "Dispersed filling of the cylindrical container (Fig. 8) resulted in the most irregular "
             "spatial structure.", ("ordering",)),
    Sentence("Results ¶6", "In this case, the contact normals concentrated at the equator as a result of the "
             "influence of the flat floor although it is presented by the weakest and the most blurred line "
             "(Fig. 8a).", ("equator_excess", "equator_weakest")),
    Sentence("Results ¶6", "The other areas of weak concentration may be observed around lines θ of approximately "
             "π/6 and 5π/6.", ("bands", "band_strength")),
    Sentence("Results ¶6", "No circles characteristic for centric filling are present.", ("circles",)),
    Sentence("Results ¶6", "Apart from some increase in values at the equator, the distribution of contact forces "
             "presents a rather chaotic pattern (Fig. 8d).", ("forces_at_concentrations", "force_density")),
    Sentence("Conclusion 1", "Based on results of numerical tests the proposed method may be regarded promising "
             "proposition in search for efficient way of visualization of the network of contact forces in a 3D "
             "assembly of spherical particles.", not_testable="an assessment of the method, not of the packings"),
    Sentence("Conclusion 1", "In the cases of influences of the filling method and the container shape on the spatial "
             "structure of the assembly the method proved to be useful tool.",
             not_testable="an assessment of the method, not of the packings"),
    Sentence("Conclusion 2", "The flat bottom of the container introduced order (crystal-like structure) to the "
             "assembly, which resulted in the concentration of the contact points at the equator (θ = π/2) and "
             "created additional lines of concentration at θ in a range from π/6 to 7π/36 and symmetrical "
             "concentration (θ in the range from 29π/36 to 5π/6).", ("equator_excess", "bands"),
             "the cause (the flat bottom) would need a container without a flat floor; the effects are tested"),
    Sentence("Conclusion 2", "The walls of the containers also introduced ordering and generated a regular pattern of "
             "contacts that were dependent on the wall shape.", ("wall_lines", "cylinder_more_diffuse")),
    Sentence("Conclusion 3", "The filling method had a strong influence on the resulting contact network.",
             ("ordering",)),
    Sentence("Conclusion 3", "Centric filling of both containers generated material of a high degree of ordering, "
             "while in-volume filling resulted in a more chaotic structure.", ("ordering",)),
    Sentence("Conclusion 3", "The structure closest to the random packing was obtained by dispersed filling of the "
             "cylindrical container.", ("ordering",)),
    Sentence("Conclusion 3", "The values of contact forces in the cuboidal container were found higher in the regions "
             "of the increased density of the contact points, while no such effect was observed in the container "
             "with cylindrical walls.", ("force_density",)),
    Sentence("Conclusion 4", "The discrete element method was found to simulate properly the effects occurring during "
             "filling of the container with spherical particles using three methods known from physical testing.",
             not_testable="compares DEM with physical tests; there is no experiment here"),
    Sentence("Conclusion 4", "The effect of cone of repose forming at the free surface of the bedding during filling "
             "was fairly well reproduced in simulations as well.",
             not_testable="not about Figs 4-8, and the paper gives no measured angle of repose to compare with"),
)


def sentences_json() -> list[dict[str, Any]]:
    """The sentence table as plain JSON values (claims.json's 'paper_sentences')."""
    return [s.to_json() for s in SENTENCES]
