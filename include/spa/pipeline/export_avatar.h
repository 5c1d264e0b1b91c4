// Rigged glTF export of an avatar: the canonical (SMPL-X rest pose, subject's shape) mesh, per
// vertex LBSNet skinning weights, the SMPL-X skeleton and vertex colours (spa/export/gltf_export.h).
#pragma once
#include "spa/body/smplx_model.h"
#include "spa/export/gltf_export.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/composite_avatar.h"

namespace spa::pipeline {

struct ExportOptions {
  mesh::MesherOptions mesher;
  int weight_neighbours = 4;  // K of the inverse-distance transfer of weights and colours to vertices
};

// Builds the rig: points posed to the rest pose (zero pose, the avatar's mean shape) and meshed;
// weights from each component's LBSNet at its template points, transferred to the vertices.
exporter::RiggedMesh avatar_rig(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options);

void export_avatar_glb(const CompositeAvatar& avatar, const body::SmplxModel& model, const fs::path& path,
                       const ExportOptions& options);

}  // namespace spa::pipeline
