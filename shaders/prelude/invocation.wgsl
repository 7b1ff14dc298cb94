// Prepended by the kernel table (src/gpu/kernels.rs) to every kernel, before its other
// preludes: one invocation of a workgroup in a 2-D dispatch (a large frame or chunk needs more
// workgroups than one dimension allows).

struct Invocation {
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) t: u32,
}

// The workgroup's index in the dispatch, row by row.
fn group_of(inv: Invocation) -> u32 {
    return inv.wid.x + inv.wid.y * inv.nwg.x;
}
