// `drape sdf`: build the level set of a triangle mesh and write it as a .vdb file, which a scene
// can name as a mesh solid's "file" (see drape/io/level_set.hpp).
#include "commands.hpp"

#include <drape/io/level_set.hpp>

#include <cstdio>
#include <memory>
#include <optional>

namespace drape::cli {
namespace {

struct SdfArgs {
  std::string mesh_file, out_file;
  std::optional<float> voxel;
  float band = drape::io::LevelSetSpec{}.band_voxels;
  std::string sign = "signed", holes = "refuse";
  std::optional<float> thickness;
};

int sdf_command(const SdfArgs& a) {
  namespace io = drape::io;
  try {
    io::SolidMesh mesh = io::read_solid_mesh(a.mesh_file);
    io::LevelSetSpec spec;
    spec.sign = a.sign == "signed" ? io::SignMode::Signed : io::SignMode::Unsigned;
    if (spec.sign == io::SignMode::Unsigned) {
      if (!a.thickness) throw CLI::ValidationError("--thickness", "is required with --sign unsigned");
      spec.thickness = *a.thickness;
    }
    std::string found;
    try {
      found = io::check_closed(mesh, a.mesh_file, spec.sign, a.holes == "fill");
    } catch (const io::OpenMeshError& e) {
      throw io::MeshError(std::string(e.what()) + "; use --holes fill to cap the holes, or --sign unsigned "
                                                  "--thickness T to make it a thin shell");
    }
    const io::Bounds bounds = io::bounds_of(mesh.positions);
    const float extent = bounds.size().maxCoeff();
    spec.voxel = a.voxel ? *a.voxel : extent / 128.0f;
    spec.band_voxels = a.band;
    std::printf("%s: %s, %zu vertices, bounding box %.4g x %.4g x %.4g\n", a.mesh_file.c_str(), found.c_str(),
                mesh.positions.size(), static_cast<double>(bounds.size().x()), static_cast<double>(bounds.size().y()),
                static_cast<double>(bounds.size().z()));
    const io::LevelSetResult r = io::build_level_set(mesh, spec, a.out_file);
    std::printf("  voxel %.4g (%.0f across), exterior band %.3g voxels, %s\n", static_cast<double>(spec.voxel),
                static_cast<double>(extent / spec.voxel), static_cast<double>(spec.band_voxels),
                spec.sign == io::SignMode::Signed ? "signed, interior filled" : "unsigned shell");
    std::printf("  %zu active voxels, %.2f MB in OpenVDB, %.2f MB sampled (%zu bricks of 8^3)\n", r.active_voxels,
                static_cast<double>(r.vdb_bytes) / 1e6, static_cast<double>(r.sampler_bytes) / 1e6,
                r.level_set.grid->brick_count());
    std::printf("  built in %.3f s; wrote %s\n", r.build_seconds, a.out_file.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape sdf: %s\n", e.what());
    return kExitBadInput;
  }
  return kExitSuccess;
}

}  // namespace

void add_sdf_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<SdfArgs>();
  CLI::App* sdf = app.add_subcommand("sdf", "Build the level set of a triangle mesh (OBJ, PLY, STL) as a .vdb file");
  sdf->add_option("mesh", args->mesh_file, "Triangle mesh, closed unless --holes fill or --sign unsigned")
      ->required()
      ->check(CLI::ExistingFile);
  sdf->add_option("--out,-o", args->out_file, "The .vdb file to write")->required();
  sdf->add_option("--voxel", args->voxel, "Voxel size in the mesh's units (default: 1/128 of its largest side)")
      ->check(CLI::PositiveNumber);
  sdf->add_option("--band", args->band, "Exterior narrow band half width in voxels")
      ->capture_default_str()
      ->check(CLI::Range(2.0f, 1e6f));
  sdf->add_option("--sign", args->sign, "signed (a closed solid) or unsigned (a thin shell, needs --thickness)")
      ->capture_default_str()
      ->check(CLI::IsMember({"signed", "unsigned"}));
  sdf->add_option("--thickness", args->thickness, "Shell thickness with --sign unsigned")->check(CLI::PositiveNumber);
  sdf->add_option("--holes", args->holes, "Open meshes: refuse, or fill (cap each hole around its centroid)")
      ->capture_default_str()
      ->check(CLI::IsMember({"refuse", "fill"}));
  sdf->final_callback([args, &exit_code] { exit_code = sdf_command(*args); });
}

}  // namespace drape::cli
