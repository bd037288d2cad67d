// Greedy half-edge-collapse simplification on a progressive mesh: the cheapest directed edge
// (from -> to, `from` moves onto `to`, so the kept vertex is an endpoint: no new positions) is
// collapsed first, found through a heap of every node's cheapest outgoing edge. Every collapse
// goes through ProgressiveMesh::collapse after why_not_collapse() == "", so the collapse forest
// records it and the result can be refined.
//
// Face count: an interior collapse removes 2 faces, a border collapse 1. When exactly one face is
// left to remove, only border collapses are taken. If none is legal then, the last border collapse
// is expanded again (two faces left) and the run finishes with an interior collapse. A mesh without
// border loses faces in pairs, so an odd difference is unreachable there: the run stops at
// target + 1 (the nearest count that keeps at least the requested detail) and says so in
// SimplifyResult::note; so does a run that runs out of legal collapses.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "terrain/pm/progressive_mesh.h"

namespace terrain {

struct SimplifyResult {
    size_t input_faces = 0;
    size_t output_faces = 0;
    size_t target_faces = 0;
    size_t collapses = 0;   // collapses made (each is a forest node)
    size_t expansions = 0;  // collapses undone to fix the parity at the end (0 or 1)
    bool exact = false;  // output_faces == target_faces
    std::string note;    // why the target was not reached, else ""
};

// The cost model of one greedy run. cost(from, to) is evaluated for visible, adjacent nodes;
// collapsed() is told about each collapse made (node = the new forest node) before new costs are
// asked for.
struct CollapseCost {
    virtual ~CollapseCost() = default;
    virtual double cost(const ProgressiveMesh& pm, uint32_t from, uint32_t to) = 0;
    // The costs of from -> each of to[0..k), bit for bit what cost() gives, into out; a model may
    // read from's data once for all of them.
    virtual void costs_from(const ProgressiveMesh& pm, uint32_t from, const uint32_t* to, size_t k, double* out) {
        for (size_t i = 0; i < k; ++i) out[i] = cost(pm, from, to[i]);
    }
    virtual void collapsed(const ProgressiveMesh& pm, uint32_t node, uint32_t from, uint32_t to) = 0;
    // True when cost(from, to) depends on `to` only through its position (and on from's own data):
    // then from -> the node of a collapse onto `to` (which keeps to's position) costs what
    // from -> to did, and the driver does not ask again.
    virtual bool by_target_position() const { return false; }
    // A hint: costs of edges at `node` are asked for next, among several nodes' (a model whose
    // per-node data misses the cache fetches it now, so the misses overlap).
    virtual void prefetch(uint32_t /*node*/) const {}
};

// The shared driver: collapses the cheapest legal directed edge until pm.face_count() == target_faces
// (or nothing legal is left). Ties (equal costs as floats) are broken by the lower moved id, then by
// the kept node's lower position leaf (the original vertex whose position it carries), so runs are
// deterministic.
SimplifyResult greedy_simplify(ProgressiveMesh& pm, size_t target_faces, CollapseCost& cost);

// Shortest edge first. Both directions of an edge cost its length, so the tie rule decides: the
// endpoint with the LOWER node id moves when that collapse is legal, else the other one.
SimplifyResult simplify_shortest_edge(ProgressiveMesh& pm, size_t target_faces);

}  // namespace terrain
