// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "SDF Bake": bakes a frame range of a .blend file with
// the SDF Render extension's command line,
//   blender -b FILE.blend -c sdf bake --out DIR/NAME_####.exr --frames A-B
// split into chunks of frames, one task per chunk. Install: copy this file
// into the "scripts" folder beside the Flamenco Manager executable and
// restart the Manager (README, "Render farms").
//
// Each task's bake skips frames whose files already exist, so a task that
// is re-queued after a worker died finishes only what is missing; exit code
// 3 (some frames failed) and 2 (bad input) fail the task with the bake's
// own message in the task log.

const JOB_TYPE = {
    label: "SDF Bake",
    description: "Bake an SDF Render scene's frames to EXR or PNG with the extension's sdf bake command",
    settings: [
        { key: "frames", type: "string", required: true,
          eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          evalInfo: { showLinkButton: true, description: "Scene frame range" },
          description: "Frames to bake, e.g. '1-250', '1-250,300' or '310-320x2'" },
        { key: "chunk_size", type: "int32", default: 10, propargs: { min: 1 }, visible: "submission",
          description: "Frames one task bakes: one Blender start (about 2 s) serves them all" },
        { key: "render_output_root", type: "string", subtype: "dir_path", required: true, visible: "submission",
          description: "Folder the frames are written to, on storage every worker shares" },
        { key: "file_name", type: "string", required: true, default: "frame_####.exr", visible: "submission",
          description: "Frame file name: a run of # is the frame number; .exr (all passes) or .png" },
        { key: "samples", type: "int32", default: 0, propargs: { min: 0 }, visible: "submission",
          description: "Anti-aliasing samples per pixel; 0 keeps the scene's own (scene.sdf.samples)" },
        { key: "scene", type: "string", eval: "C.scene.name", visible: "web",
          description: "Scene to bake" },
        { key: "blendfile", type: "string", required: true, visible: "web",
          description: "Path of the .blend file to bake" },
    ]
};

function compileJob(job) {
    const settings = job.settings;
    const chunkSize = settings.chunk_size === undefined ? 10 : settings.chunk_size;
    if (!(chunkSize >= 1)) {
        throw `chunk_size must be at least 1, not ${settings.chunk_size}`;
    }
    const name = settings.file_name || "frame_####.exr";
    if (!/\.(exr|png)$/i.test(name)) {
        throw `file_name must end in .exr or .png, not "${name}"`;
    }
    if (name.indexOf("#") < 0) {
        throw `file_name needs a run of # for the frame number, as in frame_####.exr (got "${name}")`;
    }
    const output = path.join(settings.render_output_root, name);
    for (const chunk of frameChunker(settings.frames, chunkSize)) {
        const task = author.Task(`sdf-bake-${chunk}`, "blender");
        const args = ["-c", "sdf", "bake", "--out", output, "--frames", chunk];
        if (settings.scene) {
            args.push("--scene", settings.scene);
        }
        if (settings.samples > 0) {
            args.push("--samples", `${settings.samples}`);
        }
        task.addCommand(author.Command("blender-render", {
            exe: "{blender}",
            exeArgs: "{blenderArgs}",
            argsBefore: [],
            blendfile: settings.blendfile,
            args: args,
        }));
        job.addTask(task);
    }
}
